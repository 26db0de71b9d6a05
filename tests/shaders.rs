//! Every WGSL file and every generated kernel variant parses and validates
//! with naga; the assembly fails loudly; the f64 file is generated, not
//! patched; the places that state a binding, a stride or a constant agree.
//! Needs no GPU.

use alhazen::KernelParams;
use alhazen::Precision;
use alhazen::gpu::WORKGROUP_SIZE;
use alhazen::math::real::Real;
use alhazen::shader::{Feature, Features, preprocess};
use alhazen::shader::{
    KERNEL_WGSL, REFLECTION_F64_REGIONS_WGSL, REFLECTION_F64_WGSL, REFLECTION_WGSL, VARIANTS_WGSL,
    validate_wgsl,
};
use alhazen::shader::{Role, reflect};
use alhazen::shader::{generate_f64, generate_f64_from};
use alhazen::{LightKind, MapTextures, Output, ReceiverKind, Solver, Variant};

#[test]
fn functions_file_validates_on_its_own() {
    validate_wgsl("reflection.wgsl", REFLECTION_WGSL).unwrap();
}

#[test]
fn f64_file_validates_alone_and_next_to_the_f32_file() {
    validate_wgsl("reflection_f64.wgsl", REFLECTION_F64_WGSL).unwrap();
    let source = format!("{REFLECTION_WGSL}\n{REFLECTION_F64_WGSL}");
    validate_wgsl("reflection f32 + f64", &source).unwrap();
}

/// The committed f64 file is what the generator gives now. With
/// `ALHAZEN_REGENERATE=1` the test rewrites it instead.
#[test]
fn committed_f64_file_is_generated_from_the_f32_file() {
    let generated = generate_f64().unwrap();
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/shaders/reflection_f64.wgsl");
    if std::env::var("ALHAZEN_REGENERATE").is_ok_and(|v| v == "1") {
        std::fs::write(path, &generated).unwrap();
        eprintln!("rewrote {path}");
        return;
    }
    assert!(
        generated == REFLECTION_F64_WGSL,
        "shaders/reflection_f64.wgsl is stale: run `ALHAZEN_REGENERATE=1 cargo test --test shaders`"
    );
}

#[test]
fn f64_generation_fails_loudly_on_a_missing_region_or_name() {
    // A region missing from either file.
    let no_region = REFLECTION_WGSL.replace("// #region precision\n", "");
    assert!(generate_f64_from(&no_region, REFLECTION_F64_REGIONS_WGSL).is_err());
    let no_f64_region = REFLECTION_F64_REGIONS_WGSL.replace("// #endregion exact-arithmetic\n", "");
    assert!(generate_f64_from(REFLECTION_WGSL, &no_f64_region).is_err());
    // A constant of the f32 region that the f64 region does not define.
    let new_constant = REFLECTION_WGSL.replace(
        "// #endregion precision",
        "const BISECTION_STEPS: i32 = 4;\n// #endregion precision",
    );
    let used = format!("{new_constant}\nfn uses() -> i32 {{ return BISECTION_STEPS; }}\n");
    let e = generate_f64_from(&used, REFLECTION_F64_REGIONS_WGSL).unwrap_err();
    assert!(e.to_string().contains("BISECTION_STEPS_f64"), "{e}");
    // The same constant, unused outside its region, needs no f64 twin.
    generate_f64_from(&new_constant, REFLECTION_F64_REGIONS_WGSL).unwrap();
    // An f32 constant outside the regions would keep its f32 value.
    let stray = REFLECTION_WGSL.replace(
        "// #region precision",
        "const SMALL: f32 = 1e-7;\n// #region precision",
    );
    let e = generate_f64_from(&stray, REFLECTION_F64_REGIONS_WGSL).unwrap_err();
    assert!(e.to_string().contains("SMALL"), "{e}");
}

/// The twin's per-precision constants are the ones of the WGSL files.
#[test]
fn twin_constants_are_those_of_the_wgsl_files() {
    let constant = |source: &str, name: &str| -> String {
        let line = source
            .lines()
            .find(|l| l.starts_with(&format!("const {name}:")))
            .unwrap_or_else(|| panic!("no const {name}"));
        line.split('=')
            .nth(1)
            .unwrap()
            .trim()
            .trim_end_matches(';')
            .to_string()
    };
    let f32_tol: f32 = constant(REFLECTION_WGSL, "NEWTON_TOLERANCE")
        .parse()
        .unwrap();
    let f32_steps: usize = constant(REFLECTION_WGSL, "MAX_NEWTON_STEPS")
        .parse()
        .unwrap();
    let f64_tol: f64 = constant(REFLECTION_F64_WGSL, "NEWTON_TOLERANCE_f64")
        .parse()
        .unwrap();
    let f64_steps: usize = constant(REFLECTION_F64_WGSL, "MAX_NEWTON_STEPS_f64")
        .parse()
        .unwrap();
    assert_eq!(
        (f32_tol, f32_steps),
        (f32::NEWTON_TOLERANCE, f32::MAX_NEWTON_STEPS)
    );
    assert_eq!(
        (f64_tol, f64_steps),
        (f64::NEWTON_TOLERANCE, f64::MAX_NEWTON_STEPS)
    );
    let wg: u32 = constant(KERNEL_WGSL, "WORKGROUP_SIZE")
        .trim_end_matches('u')
        .parse()
        .unwrap();
    assert_eq!(wg, WORKGROUP_SIZE);
    assert!(KERNEL_WGSL.contains(&format!("@workgroup_size({WORKGROUP_SIZE})")));
}

#[test]
fn every_wgsl_file_in_shaders_dir_is_covered() {
    // A new shader file must be added to this test (and to the crate).
    let mut files: Vec<String> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    files.sort();
    assert_eq!(
        files,
        [
            "kernel.wgsl",
            "reflection.wgsl",
            "reflection_f64.wgsl",
            "reflection_f64_regions.wgsl",
            "variants.wgsl"
        ]
    );
}

fn all_variants() -> Vec<Variant> {
    let mut variants = Vec::new();
    for receivers in [
        ReceiverKind::Points,
        ReceiverKind::PlaneGrid,
        ReceiverKind::EnvGrid,
    ] {
        // Every subset of outputs, with the default solver and both lights.
        for mask in 1u32..(1 << Output::ALL.len()) {
            let outputs: Vec<Output> = Output::ALL
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, &o)| o)
                .collect();
            variants.push(Variant::new(receivers, &outputs).unwrap());
        }
        // Every other solver, with the fewest and the most outputs.
        for solver in [
            Solver::StoreOnly,
            Solver::FixedNewton(2),
            Solver::ClosedForm,
            Solver::F64,
        ] {
            for outputs in [&[Output::Normal][..], &Output::ALL[..]] {
                variants.push(
                    Variant::new(receivers, outputs)
                        .unwrap()
                        .with_solver(solver),
                );
            }
        }
        // f64 end to end: every subset of outputs.
        {
            for mask in 1u32..(1 << Output::ALL.len()) {
                let outputs: Vec<Output> = Output::ALL
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| mask & (1 << i) != 0)
                    .map(|(_, &o)| o)
                    .collect();
                variants.push(
                    Variant::new(receivers, &outputs)
                        .unwrap()
                        .with_precision(Precision::F64),
                );
            }
        }
        // Packed normals, with the fewest and the most outputs, and the
        // floor.
        for outputs in [&[Output::Normal][..], &Output::ALL[..]] {
            let packed = Variant::new(receivers, outputs)
                .unwrap()
                .with_packed_normals();
            variants.push(packed.clone().with_solver(Solver::StoreOnly));
            variants.push(packed);
        }
        // Texture maps on grids, in both formats, each map alone and all.
        if receivers != ReceiverKind::Points {
            let maps = [Output::Normal, Output::Mask, Output::Irradiance];
            for format in [MapTextures::Rgba16Float, MapTextures::Rgba32Float] {
                for outputs in maps.iter().map(std::slice::from_ref).chain([&maps[..]]) {
                    let v = Variant::new(receivers, outputs)
                        .unwrap()
                        .with_textures(format);
                    v.check().unwrap();
                    variants.push(v);
                }
            }
        }
    }
    variants
}

#[test]
fn texture_and_packed_variants_refuse_what_they_cannot_hold() {
    let textures = |kind, outputs: &[Output]| {
        Variant::new(kind, outputs)
            .unwrap()
            .with_textures(MapTextures::Rgba32Float)
    };
    assert!(
        textures(ReceiverKind::Points, &[Output::Normal])
            .check()
            .is_err()
    );
    assert!(
        textures(ReceiverKind::PlaneGrid, &[Output::Point])
            .check()
            .is_err()
    );
    let wide = textures(ReceiverKind::EnvGrid, &[Output::Normal]).with_precision(Precision::F64);
    assert!(wide.check().is_err());
    let packed = Variant::new(ReceiverKind::Points, &[Output::Normal])
        .unwrap()
        .with_packed_normals();
    assert_eq!(packed.stride(Output::Normal), 4);
    assert!(
        packed
            .clone()
            .with_precision(Precision::F64)
            .check()
            .is_err()
    );
    // Each texture map is a write-only storage texture in the layout.
    let v = textures(ReceiverKind::PlaneGrid, &[Output::Normal, Output::Mask]);
    let module = validate_wgsl(&v.name(), &v.wgsl().unwrap()).unwrap();
    let formats: Vec<_> = reflect(&v.name(), &module)
        .unwrap()
        .into_iter()
        .map(|b| b.texture)
        .collect();
    assert_eq!(
        formats,
        [
            None,
            Some(naga::StorageFormat::Rgba32Float),
            Some(naga::StorageFormat::R32Uint)
        ]
    );
}

#[test]
fn every_kernel_variant_validates() {
    for variant in all_variants() {
        let source = variant.wgsl().unwrap();
        if let Err(e) = validate_wgsl(&variant.name(), &source) {
            panic!("{e}");
        }
    }
}

#[test]
fn preprocessor_selects_branches_and_rejects_unbalanced_directives() {
    let src = "a\n//#if out_mask\nb\n//#if !out_point\nc\n//#else\nd\n//#endif\n//#else\ne\n//#endif\nf\n";
    let on = |features: &[Feature]| features.iter().copied().collect::<Features>();
    assert_eq!(
        preprocess("t", src, &on(&[Feature::OutMask])).unwrap(),
        "a\nb\nc\nf\n"
    );
    assert_eq!(
        preprocess("t", src, &on(&[Feature::OutMask, Feature::OutPoint])).unwrap(),
        "a\nb\nd\nf\n"
    );
    assert_eq!(preprocess("t", src, &on(&[])).unwrap(), "a\ne\nf\n");
    assert!(preprocess("t", "//#if out_mask\n", &on(&[])).is_err());
    assert!(preprocess("t", "//#endif\n", &on(&[])).is_err());
}

#[test]
fn an_unknown_feature_or_directive_is_an_error_naming_it() {
    let none = Features::default();
    // A misspelt feature would otherwise silently drop its block.
    let e = preprocess("k.wgsl", "//#if out_normals\nx\n//#endif\n", &none).unwrap_err();
    assert!(
        e.to_string().contains("out_normals") && e.to_string().contains("k.wgsl line 1"),
        "{e}"
    );
    assert!(preprocess("k.wgsl", "//#if !light_directional\n//#endif\n", &none).is_err());
    assert!(preprocess("k.wgsl", "//#elif out_mask\n", &none).is_err());
    // Every directive of the shipped files names a known feature.
    for (name, source) in [
        ("kernel.wgsl", KERNEL_WGSL),
        ("variants.wgsl", VARIANTS_WGSL),
    ] {
        preprocess(name, source, &none).unwrap();
    }
}

#[test]
fn point_and_directional_pipelines_share_one_text() {
    let v = Variant::new(ReceiverKind::EnvGrid, &Output::ALL).unwrap();
    let directional = v.clone().with_light(LightKind::Directional);
    assert_eq!(v.wgsl().unwrap(), directional.wgsl().unwrap());
    assert_eq!(v.overrides(), [("LIGHT_W", 1.0)]);
    assert_eq!(directional.overrides(), [("LIGHT_W", 0.0)]);
    let k3 = v.clone().with_solver(Solver::FixedNewton(3));
    assert_eq!(
        k3.wgsl().unwrap(),
        v.with_solver(Solver::FixedNewton(9)).wgsl().unwrap()
    );
    assert!(k3.overrides().contains(&("FIXED_NEWTON_STEPS", 3.0)));
}

/// The overrides a pipeline sets, applied as wgpu applies them: the
/// directional and `newton-K` pipelines are checked without a GPU too.
#[test]
fn every_pipeline_validates_with_its_overrides_applied() {
    use naga::valid::{Capabilities, ValidationFlags, Validator};
    let mut checked = 0;
    for receivers in ReceiverKind::ALL {
        for solver in [
            Solver::Robust,
            Solver::FixedNewton(1),
            Solver::FixedNewton(16),
            Solver::ClosedForm,
        ] {
            for light in [LightKind::Point, LightKind::Directional] {
                let v = Variant::new(receivers, &Output::ALL)
                    .unwrap()
                    .with_solver(solver)
                    .with_light(light);
                let module = validate_wgsl(&v.name(), &v.wgsl().unwrap()).unwrap();
                let info = Validator::new(ValidationFlags::all(), Capabilities::all())
                    .validate(&module)
                    .unwrap();
                let constants = v
                    .overrides()
                    .into_iter()
                    .map(|(k, x)| (k.to_string(), x))
                    .collect();
                let (processed, _) = naga::back::pipeline_constants::process_overrides(
                    &module,
                    &info,
                    Some((naga::ShaderStage::Compute, "main")),
                    &constants,
                )
                .unwrap_or_else(|e| panic!("{}: {e}", v.name()));
                Validator::new(ValidationFlags::all(), Capabilities::all())
                    .validate(&processed)
                    .unwrap_or_else(|e| panic!("{}: {e:?}", v.name()));
                assert!(
                    processed.overrides.iter().all(|(_, o)| o.init.is_some()),
                    "{}",
                    v.name()
                );
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 24);
}

/// The binding table of the `gpu` module docs, read from its source.
fn documented_bindings() -> Vec<(u32, String, u64)> {
    let source = include_str!("../src/gpu/mod.rs");
    source
        .lines()
        .filter_map(|l| l.strip_prefix("//! | "))
        .filter_map(|row| {
            let cells: Vec<&str> = row.split('|').map(str::trim).collect();
            let binding = cells.first()?.parse().ok()?;
            Some((binding, cells[1].to_string(), cells[3].parse().ok()?))
        })
        .collect()
}

#[test]
fn documented_bindings_and_strides_are_those_of_the_shader() {
    let documented = documented_bindings();
    assert_eq!(documented.len(), 9, "{documented:?}");
    let mut seen = Vec::new();
    for receivers in ReceiverKind::ALL {
        let variant = Variant::new(receivers, &Output::ALL).unwrap();
        let module = validate_wgsl(&variant.name(), &variant.wgsl().unwrap()).unwrap();
        for b in reflect(&variant.name(), &module).unwrap() {
            let row = (b.binding, b.name.clone(), b.size);
            assert!(
                documented.contains(&row),
                "{row:?} is not in the table {documented:?}"
            );
            match b.role {
                Role::Params => assert_eq!(b.size, KernelParams::uniform_size(variant.precision)),
                Role::Output(o) => {
                    assert_eq!(b.size, o.stride(), "{o:?}");
                    assert!(b.writable);
                }
                Role::Input => assert!(!b.writable),
                role => panic!("{role:?}: a role this test does not know"),
            }
            seen.push(row);
        }
    }
    for row in &documented {
        assert!(
            seen.contains(row),
            "{row:?} documented but not in any variant"
        );
    }
}

/// Names of the functions left in a variant's module once everything the
/// entry point cannot reach is compacted away.
fn reachable_functions(variant: &Variant) -> Vec<String> {
    let source = variant.wgsl().unwrap();
    let mut module = validate_wgsl(&variant.name(), &source).unwrap();
    naga::compact::compact(&mut module, naga::compact::KeepUnused::No);
    module
        .functions
        .iter()
        .filter_map(|(_, f)| f.name.clone())
        .collect()
}

#[test]
fn mask_only_variant_contains_no_solver() {
    for receivers in [
        ReceiverKind::Points,
        ReceiverKind::PlaneGrid,
        ReceiverKind::EnvGrid,
    ] {
        let mask = Variant::new(receivers, &[Output::Mask]).unwrap();
        let functions = reachable_functions(&mask);
        for solver_fn in ["solve_in_plane", "reflection_residual", "reflection_point"] {
            assert!(
                !functions.iter().any(|f| f == solver_fn),
                "{}: {solver_fn} is reachable: {functions:?}",
                mask.name()
            );
        }
        assert!(
            functions.iter().any(|f| f == "is_shadowed"),
            "{functions:?}"
        );
        // The same check on the full variant must find the solver, or it proves nothing.
        let full = Variant::new(receivers, &Output::ALL).unwrap();
        let functions = reachable_functions(&full);
        assert!(
            functions.iter().any(|f| f == "solve_in_plane"),
            "{functions:?}"
        );
    }
}

#[test]
fn variants_declare_only_the_bindings_they_use() {
    let variant = Variant::new(ReceiverKind::PlaneGrid, &[Output::Normal]).unwrap();
    let module = validate_wgsl(&variant.name(), &variant.wgsl().unwrap()).unwrap();
    let bindings: Vec<u32> = module
        .global_variables
        .iter()
        .filter_map(|(_, g)| g.binding.as_ref().map(|b| b.binding))
        .collect();
    assert_eq!(bindings, [0, 2]);
    let full = Variant::new(ReceiverKind::Points, &Output::ALL).unwrap();
    let module = validate_wgsl(&full.name(), &full.wgsl().unwrap()).unwrap();
    let reflected: Vec<u32> = reflect(&full.name(), &module)
        .unwrap()
        .iter()
        .map(|b| b.binding)
        .collect();
    assert_eq!(reflected, [0, 1, 2, 3, 4, 5, 6, 7]);
}
/// WGSL builtins whose accuracy the spec leaves loose (absolute error bounds,
/// or bounds inherited from exp/log): the solve must not rest on them.
const TRANSCENDENTAL_BUILTINS: [&str; 18] = [
    "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh", "asinh", "acosh",
    "atanh", "exp", "exp2", "log", "log2",
    "pow",
    // Not inverseSqrt: WGSL bounds it to 2 ULP, and defines sqrt's accuracy
    // as inherited from 1 / inverseSqrt, so it is no looser than sqrt.
];

/// Names of the transcendental builtins called in `source`, comments ignored.
fn transcendental_calls(source: &str) -> Vec<String> {
    let mut found = Vec::new();
    for line in source.lines() {
        let code = line.split("//").next().unwrap_or("");
        let chars: Vec<char> = code.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            if chars[i].is_alphabetic() || chars[i] == '_' {
                let start = i;
                while i < chars.len() && (chars[i].is_alphanumeric() || chars[i] == '_') {
                    i += 1;
                }
                let name: String = chars[start..i].iter().collect();
                let next = chars[i..].iter().find(|c| !c.is_whitespace());
                let is_field = start > 0 && chars[start - 1] == '.';
                if next == Some(&'(')
                    && !is_field
                    && TRANSCENDENTAL_BUILTINS.contains(&name.as_str())
                {
                    found.push(name);
                }
            } else {
                i += 1;
            }
        }
    }
    found
}

#[test]
fn scanner_finds_transcendental_calls_and_ignores_comments_and_names() {
    assert_eq!(
        transcendental_calls("let x = sin(y) + atan2 (a, b);"),
        ["sin", "atan2"]
    );
    assert!(transcendental_calls("// cos(x) in a comment\nlet sin_sigma = sinh_ok(x);").is_empty());
    assert_eq!(
        transcendental_calls("let z = pow(x, 2.0); // sqrt"),
        ["pow"]
    );
}

#[test]
fn kernel_uses_no_transcendental_builtins() {
    for (name, source) in [
        ("reflection.wgsl", REFLECTION_WGSL),
        ("reflection_f64.wgsl", REFLECTION_F64_WGSL),
        ("kernel.wgsl", KERNEL_WGSL),
    ] {
        let calls = transcendental_calls(source);
        assert!(calls.is_empty(), "{name} calls {calls:?}");
    }
}
