// Alternative root finders, for the error-against-run-time report only.
// Functions only; appended after `reflection.wgsl`, whose stages they reuse,
// and included in a kernel variant only when its solver needs them; the
// `//#if` lines select the variant's solver (`Solver` in
// src/shader/variant.rs). They have no CPU twins: they exist to be measured
// on the GPU against the f64 reference (see src/math/twin.rs).

//#if solver_fixed
// Fixed number of Newton steps: an override, set by the host for newton-K.
override FIXED_NEWTON_STEPS: i32;
// Same bracket, guess and residual as `solve_in_plane`, but no convergence
// test and no bisection fallback: each step is only clamped to the bracket.
fn solve_in_plane_fixed(h: vec2<f32>, light: BodyTerms, receiver: BodyTerms) -> f32 {
    let bracket = visible_bracket(h, light, receiver);
    var tau = initial_guess(h, light, receiver, bracket);
    for (var i = 0; i < FIXED_NEWTON_STEPS; i++) {
        let r = reflection_residual(tau, h, light, receiver);
        tau = clamp(tau - r.x / r.y, bracket.x, bracket.y);
    }
    return tau;
}


//#endif
//#if solver_closed_form
// Largest real root of m^3 + a m^2 + b m + c = 0 (Cardano / Viete).
fn cubic_largest_root(a: f32, b: f32, c: f32) -> f32 {
    let q = (a * a - 3.0 * b) / 9.0;
    let r = (2.0 * a * a * a - 9.0 * a * b + 27.0 * c) / 54.0;
    let q3 = q * q * q;
    if r * r < q3 {
        let theta = acos(clamp(r / sqrt(q3), -1.0, 1.0));
        return -2.0 * sqrt(q) * cos((theta + 6.2831853) / 3.0) - a / 3.0;
    }
    let big_a = -sign(r) * pow(abs(r) + sqrt(r * r - q3), 1.0 / 3.0);
    var big_b = 0.0;
    if big_a != 0.0 {
        big_b = q / big_a;
    }
    return big_a + big_b - a / 3.0;
}

// Eberly's scaled quartic (see `eberly_roots` in src/math/eberly.rs) solved in
// closed form with Ferrari's method in f32: the textbook approach, using
// acos, cos and pow. The root with x > 0, y > 0 nearest the bracket is kept.
fn solve_closed_form(h: vec2<f32>, light: BodyTerms, receiver: BodyTerms) -> f32 {
    let p = light.inv;
    let q = receiver.inv;
    let cos_sigma = (h.x - h.y) * (h.x + h.y);
    let sin_sigma = 2.0 * h.x * h.y;
    let s2 = sin_sigma * sin_sigma;
    let a4 = 4.0 * s2;
    let b = (-4.0 * p * s2) / a4;
    let c = (p * p + q * q + 2.0 * p * q * cos_sigma - 4.0) / a4;
    let d = (2.0 * (p - q * cos_sigma)) / a4;
    let e = ((1.0 - q) * (1.0 + q)) / a4;
    // Depressed quartic z^4 + dp z^2 + dq z + dr, Y = z - b/4.
    let shift = b / 4.0;
    let dp = c - 6.0 * shift * shift;
    let dq = d - 2.0 * c * shift + 8.0 * shift * shift * shift;
    let dr = e - d * shift + c * shift * shift - 3.0 * shift * shift * shift * shift;
    // Resolvent: y^3 - (dp/2) y^2 - dr y + (4 dp dr - dq^2)/8 = 0.
    let y = cubic_largest_root(-0.5 * dp, -dr, (4.0 * dp * dr - dq * dq) / 8.0);
    let s = sqrt(max(2.0 * y - dp, 0.0));
    var roots = array<f32, 4>(-1.0, -1.0, -1.0, -1.0);
    var t = 0.0;
    if s > 0.0 {
        t = dq / (2.0 * s);
    }
    // z^2 - s z + (y + t) = 0 and z^2 + s z + (y - t) = 0.
    let d1 = s * s - 4.0 * (y + t);
    if d1 >= 0.0 {
        roots[0] = 0.5 * (s + sqrt(d1)) - shift;
        roots[1] = 0.5 * (s - sqrt(d1)) - shift;
    }
    let d2 = s * s - 4.0 * (y - t);
    if d2 >= 0.0 {
        roots[2] = 0.5 * (-s + sqrt(d2)) - shift;
        roots[3] = 0.5 * (-s - sqrt(d2)) - shift;
    }
    let bracket = visible_bracket(h, light, receiver);
    var best = 0.5 * (bracket.x + bracket.y);
    var best_distance = 1e30;
    for (var i = 0; i < 4; i++) {
        let yy = roots[i];
        let xx = (1.0 + p * yy - 2.0 * yy * yy) / (q + 2.0 * yy * cos_sigma);
        if yy > 0.0 && xx > 0.0 {
            let n = vec2<f32>(xx * cos_sigma + yy, xx * sin_sigma);
            let tau = n.y / (length(n) + n.x);
            let distance = max(bracket.x - tau, tau - bracket.y);
            if distance < best_distance {
                best_distance = distance;
                best = tau;
            }
        }
    }
    return clamp(best, bracket.x, bracket.y);
}

//#endif

// The default stages around this variant's root finder.
fn reflection_point_variant(s: vec3<f32>, light: PreparedLight) -> Reflection {
    let receiver = body_terms(s);
    if receiver.inside {
        return Reflection(vec3<f32>(nan_f32()), STATUS_INSIDE);
    }
    let sigma = sigma_frame(s, light);
    if is_shadowed(sigma.h, light.terms, receiver) {
        return Reflection(vec3<f32>(nan_f32()), STATUS_SHADOWED);
    }
    let frame = plane_frame(sigma, light);
//#if solver_fixed
    let tau = solve_in_plane_fixed(frame.half_sigma, light.terms, receiver);
//#endif
//#if solver_closed_form
    let tau = solve_closed_form(frame.half_sigma, light.terms, receiver);
//#endif
    return Reflection(normal_from_tau(frame, tau), STATUS_LIT);
}
