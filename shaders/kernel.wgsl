// Entry point of the crate's compute kernel: one invocation per receiver.
//
// This file is appended to `reflection.wgsl` (the maths) and specialised by
// the host before it is compiled: lines between `//#if FEATURE` and
// `//#endif` (with an optional `//#else`) are kept only when the variant has
// that feature, so a pipeline contains exactly the bindings, receiver
// generator and outputs that its scene uses. See src/shader/assemble.rs; an
// unknown feature name is an error there.
//
// Features: receivers_points | receivers_plane | receivers_env (exactly one),
// out_normal, out_mask, out_point, out_path_length, out_incidence,
// out_irradiance (any subset), needs_solve and needs_world (set by the host
// from the outputs), and one solver: solver_robust (default), solver_fixed,
// solver_closed_form, solver_f64, or store_only (the timing floor: writes
// the same outputs, solves nothing), and precision_f64: f64 end to end
// (f64 receivers, light, grid and grid table in, f64 outputs; every receiver kind,
// the robust solve of reflection_f64.wgsl; needs SHADER_F64). The storage of
// the maps: textures (grids: the normal, irradiance and mask maps into 2-D
// storage textures, texel (col, row) = grid receiver (col, row); with
// textures_rgba16float the float maps are rgba16float, else rgba32float) and
// packed_normal (each normal in one u32: octahedral, 2 x 16-bit snorm).
//
// The bindings below are the one copy of the binding numbers: the host reads
// the bind-group layout of each variant from its naga module by these names
// (src/shader/bindings.rs).

// The scalar of receivers and outputs: f32, or f64 end to end.
//#if precision_f64
alias real = f64;
//#else
alias real = f32;
//#endif

//#if precision_f64
// The light, prepared in f64 on the host, and the grid and sphere in f64,
// for the f64 end-to-end kernel.
struct WideParams {
    light: vec4<f64>,
    light_dir: vec4<f64>,
    light_u: vec4<f64>,
    light_terms: vec4<f64>,
    origin: vec4<f64>,
    axis_u: vec4<f64>,
    axis_v: vec4<f64>,
    sphere: vec4<f64>,
    axis_w: vec4<f64>,
}
//#endif

// The dispatch's parameters, in the precision's layout: 160 bytes for the
// f32 kernels, 320 for f64 end to end. The host's twins are `UniformF32` and
// `UniformF64` in src/gpu/params.rs (same fields, same layout, sizes
// asserted there), written from `KernelParams`.
struct Params {
//#if precision_f64
    // The light, grid and sphere in f64: the f64 end-to-end kernel reads
    // nothing else but the four words below.
    wide: WideParams,
//#else
    // Light in sphere-local homogeneous form: w = 1 point, w = 0 directional.
    light: vec4<f32>,
    // The light prepared by the host in f64 (see `PreparedLight`): the
    // scaled direction, the unit direction, and the distance terms
    // (1/d, 1 - 1/d, tan(alpha/2), 1 - tan(alpha/2)).
    light_dir: vec4<f32>,
    light_u: vec4<f32>,
    light_terms: vec4<f32>,
    // Grid origin, sphere-local (plane: corner of the first cell; env: map centre).
    origin: vec4<f32>,
    // Plane: step between columns. Env: map x axis times its radius.
    axis_u: vec4<f32>,
    // Plane: step between rows. Env: map y axis times its radius.
    axis_v: vec4<f32>,
    // Env: map z (up) axis times its radius. Unused by the plane grid.
    axis_w: vec4<f32>,
    // World sphere centre (xyz) and radius (w), for world-space outputs.
    sphere: vec4<f32>,
//#endif
    // Receivers in this dispatch.
    count: u32,
    // Grids: the grid row of this dispatch's first receiver (dispatches
    // cover whole rows). Points: unused.
    first: u32,
    // Grid columns.
    width: u32,
    // Light intensity (point) or beam irradiance (directional).
    intensity: f32,
}

@group(0) @binding(0) var<uniform> params: Params;
//#if receivers_points
@group(0) @binding(1) var<storage, read> receivers: array<vec4<real>>;
//#endif
//#if receivers_env
@group(0) @binding(1) var<storage, read> grid_table: array<vec2<real>>;
//#endif
//#if out_normal
//#if textures
//#if textures_rgba16float
@group(0) @binding(2) var out_normal: texture_storage_2d<rgba16float, write>;
//#else
@group(0) @binding(2) var out_normal: texture_storage_2d<rgba32float, write>;
//#endif
//#else
//#if packed_normal
@group(0) @binding(2) var<storage, read_write> out_normal: array<u32>;
//#else
@group(0) @binding(2) var<storage, read_write> out_normal: array<vec4<real>>;
//#endif
//#endif
//#endif
//#if out_mask
//#if textures
@group(0) @binding(3) var out_mask: texture_storage_2d<r32uint, write>;
//#else
@group(0) @binding(3) var<storage, read_write> out_mask: array<u32>;
//#endif
//#endif
//#if out_point
@group(0) @binding(4) var<storage, read_write> out_point: array<vec4<real>>;
//#endif
//#if out_path_length
@group(0) @binding(5) var<storage, read_write> out_path_length: array<real>;
//#endif
//#if out_incidence
@group(0) @binding(6) var<storage, read_write> out_incidence: array<real>;
//#endif
//#if out_irradiance
//#if textures
//#if textures_rgba16float
@group(0) @binding(7) var out_irradiance: texture_storage_2d<rgba16float, write>;
//#else
@group(0) @binding(7) var out_irradiance: texture_storage_2d<rgba32float, write>;
//#endif
//#else
@group(0) @binding(7) var<storage, read_write> out_irradiance: array<real>;
//#endif
//#endif

const WORKGROUP_SIZE: u32 = 64u;

// The light's homogeneous w, fixed per pipeline (an override, set by the
// host from the variant's light kind) rather than read from params, so that
// the compiler drops the other light's code.
override LIGHT_W: f32;

// The scalar helpers and grid parameters of each precision.
//#if precision_f64
fn length_real(v: vec3<f64>) -> f64 {
    return length_scaled_f64(v);
}
fn nan_real() -> f64 {
    return nan_f32_f64();
}
fn grid_plane(col: u32, row: u32) -> vec3<f64> {
    let fc = f64(col) + 0.5;
    let fr = f64(row) + 0.5;
    return params.wide.origin.xyz + fc * params.wide.axis_u.xyz + fr * params.wide.axis_v.xyz;
}
fn grid_origin() -> vec3<f64> {
    return params.wide.origin.xyz;
}
fn grid_axes() -> mat3x3<f64> {
    return mat3x3<f64>(params.wide.axis_u.xyz, params.wide.axis_v.xyz, params.wide.axis_w.xyz);
}
//#else
fn length_real(v: vec3<f32>) -> f32 {
    return length_scaled(v);
}
fn nan_real() -> f32 {
    return nan_f32();
}
fn grid_plane(col: u32, row: u32) -> vec3<f32> {
    let fc = f32(col) + 0.5;
    let fr = f32(row) + 0.5;
    return params.origin.xyz + fc * params.axis_u.xyz + fr * params.axis_v.xyz;
}
fn grid_origin() -> vec3<f32> {
    return params.origin.xyz;
}
fn grid_axes() -> mat3x3<f32> {
    return mat3x3<f32>(params.axis_u.xyz, params.axis_v.xyz, params.axis_w.xyz);
}
//#endif

//#if packed_normal
// A unit vector in 4 bytes: its octahedral map (the L1 sphere folded onto
// the square [-1, 1]^2), each coordinate a 16-bit snorm. The host's decoder
// is `unpack_normal` in src/gpu/packed.rs.
fn pack_normal(n: vec3<f32>) -> u32 {
    let p = n.xy / (abs(n.x) + abs(n.y) + abs(n.z));
    let sign_p = select(vec2<f32>(-1.0), vec2<f32>(1.0), p >= vec2<f32>(0.0));
    let folded = select(p, (1.0 - abs(p.yx)) * sign_p, n.z < 0.0);
    return pack2x16snorm(folded);
}
//#endif

// Sphere-local position of receiver `i` of this dispatch, at grid column
// `col` and grid row `row` (grids only).
// Its f32 twin is `receiver_position` in src/grid.rs (same operations).
fn receiver_position(i: u32, col: u32, row: u32) -> vec3<real> {
//#if receivers_points
    return receivers[i].xyz;
//#endif
//#if receivers_plane
    return grid_plane(col, row);
//#endif
//#if receivers_env
    // Per-column (cos, sin) of longitude, then per-row (cos, sin) of latitude.
    let lon = grid_table[col];
    let lat = grid_table[params.width + row];
    let axes = grid_axes();
    let horizontal = lon.x * axes[0] + lon.y * axes[1];
    return grid_origin() + lat.x * horizontal + lat.y * axes[2];
//#endif
}

@compute @workgroup_size(64)
fn main(
    @builtin(workgroup_id) wg: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) li: u32,
) {
//#if receivers_points
    // Points: a 2-D dispatch so that more than 65535 workgroups fit in one.
    let i = (wg.y * nwg.x + wg.x) * WORKGROUP_SIZE + li;
    if i >= params.count {
        return;
    }
    let col = 0u;
    let row = 0u;
//#else
    // Grids: x runs along a row, y over rows, so no integer division is needed.
    let col = wg.x * WORKGROUP_SIZE + li;
    if col >= params.width {
        return;
    }
    let i = wg.y * params.width + col;
    let row = params.first + wg.y;
//#endif
    let s = receiver_position(i, col, row);
//#if precision_f64
    let wide = params.wide;
    let light = vec4<f64>(wide.light.xyz, f64(LIGHT_W));
    let prepared = prepared_light_f64(wide.light_dir.xyz, wide.light_u.xyz, wide.light_terms);
    let light_u = wide.light_u.xyz;
    let sphere_centre = wide.sphere.xyz;
    let sphere_radius = wide.sphere.w;
    let intensity = f64(params.intensity);
//#if needs_solve
    let r = reflection_point_prepared_f64(s, prepared);
    let status = r.status;
    let n = r.normal;
//#else
    let status = receiver_status_prepared_f64(s, prepared);
//#endif
//#else
    let light = vec4<f32>(params.light.xyz, LIGHT_W);
    let prepared = prepared_light(params.light_dir.xyz, params.light_u.xyz, params.light_terms);
    let light_u = params.light_u.xyz;
    let sphere_centre = params.sphere.xyz;
    let sphere_radius = params.sphere.w;
    let intensity = params.intensity;
//#if store_only
    let status = select(STATUS_INSIDE, STATUS_LIT, s.x > 0.0);
    let n = s;
//#else
//#if needs_solve
//#if solver_robust
    let r = reflection_point_prepared(s, prepared);
//#endif
//#if solver_fixed
    let r = reflection_point_variant(s, prepared);
//#endif
//#if solver_closed_form
    let r = reflection_point_variant(s, prepared);
//#endif
//#if solver_f64
    let r64 = reflection_point_f64(vec3<f64>(s), vec4<f64>(light));
    let r = Reflection(vec3<f32>(r64.normal), r64.status);
//#endif
    let status = r.status;
    let n = r.normal;
//#else
    let status = receiver_status_prepared(s, prepared);
//#endif
//#endif
//#endif
//#if textures
    let texel = vec2<u32>(col, row);
//#endif
//#if out_mask
//#if textures
    textureStore(out_mask, texel, vec4<u32>(status, 0u, 0u, 0u));
//#else
    out_mask[i] = status;
//#endif
//#endif
//#if out_normal
//#if textures
    textureStore(out_normal, texel, vec4<f32>(n, 0.0));
//#else
//#if packed_normal
    out_normal[i] = select(0u, pack_normal(n), status == STATUS_LIT);
//#else
    out_normal[i] = vec4<real>(n, 0.0);
//#endif
//#endif
//#endif
//#if needs_world
    // Its f64 twin is `optics` in src/math/optics.rs.
    let nan = nan_real();
    let lit = status == STATUS_LIT;
    // Lengths in sphere-local units (radii).
    let to_receiver = s - n;
    let d2 = length_real(to_receiver);
    var d1: real;
    var cos_raw: real;
    if LIGHT_W == 0.0 {
        cos_raw = dot(n, light_u);
        // A light at infinity: the first leg runs from the wavefront that
        // touches the sphere (the plane normal to the beam through C + R u)
        // to P, 1 - cos(theta) radii, >= 0 and 0 at the sub-light point.
        d1 = 1.0 - clamp(cos_raw, 0.0, 1.0);
    } else {
        let to_light = light.xyz - n;
        d1 = length_real(to_light);
        cos_raw = dot(n, to_light) / d1;
    }
    // cos(theta) in [0, 1]: exactly 0 at grazing, and never the negative
    // value rounding can give a lit point within an ulp of grazing.
    let cos_incidence = clamp(cos_raw, 0.0, 1.0);
//#endif
//#if out_point
    out_point[i] = select(vec4<real>(nan), vec4<real>(sphere_centre + sphere_radius * n, 1.0), lit);
//#endif
//#if out_path_length
    out_path_length[i] = select(nan, sphere_radius * (d1 + d2), lit);
//#endif
//#if out_incidence
    out_incidence[i] = select(nan, cos_incidence, lit);
//#endif
//#if out_irradiance
    // Coddington: 1/rho_t = 1/d1 + 2/cos, 1/rho_s = 1/d1 + 2 cos (radius 1);
    // E = E0 / ((1 + d2/rho_t) (1 + d2/rho_s)), E0 the irradiance arriving at
    // the sphere, normal to the ray. The tangential factor is multiplied by
    // cos so that nothing divides by cos: E = E0 cos / (cos (1 + d2/d1) +
    // 2 d2) / (1 + d2 (1/d1 + 2 cos)). Both denominators are > 0 for a lit
    // receiver (d2 > 0), so E >= 0 always, and E = 0 exactly at grazing
    // (cos = 0: the reflected beam is spread over an infinite angle).
    // Its f64 twin is `spreading` in src/math/optics.rs.
    var e0 = intensity;
    var inv_d1: real = 0.0;
    if LIGHT_W != 0.0 {
        inv_d1 = 1.0 / d1;
        e0 = intensity * inv_d1 * inv_d1 / (sphere_radius * sphere_radius);
    }
    let tangential = cos_incidence * (1.0 + d2 * inv_d1) + 2.0 * d2;
    let sagittal = 1.0 + d2 * (inv_d1 + 2.0 * cos_incidence);
    let e = select(0.0, e0 * cos_incidence / tangential / sagittal, lit);
//#if textures
    textureStore(out_irradiance, texel, vec4<f32>(e, 0.0, 0.0, 1.0));
//#else
    out_irradiance[i] = e;
//#endif
//#endif
}
