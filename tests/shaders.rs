//! Every WGSL file and every generated kernel variant parses and validates
//! with naga. Needs no GPU.

use alhazen::kernel::{LightKind, Output, ReceiverKind, Solver, Variant};
use alhazen::shader::{KERNEL_WGSL, REFLECTION_WGSL, preprocess, validate_wgsl};

#[test]
fn functions_file_validates_on_its_own() {
    validate_wgsl("reflection.wgsl", REFLECTION_WGSL).unwrap();
}

#[test]
fn f64_twin_validates_next_to_the_f32_file() {
    let source = format!(
        "{REFLECTION_WGSL}\n{}",
        alhazen::shader::reflection_wgsl_f64().unwrap()
    );
    validate_wgsl("reflection f32 + f64", &source).unwrap();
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
    assert_eq!(files, ["kernel.wgsl", "reflection.wgsl", "variants.wgsl"]);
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
            for light in [LightKind::Point, LightKind::Directional] {
                variants.push(Variant::new(receivers, &outputs).unwrap().with_light(light));
            }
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
    }
    variants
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
    let src = "a\n//#if x\nb\n//#if !y\nc\n//#else\nd\n//#endif\n//#else\ne\n//#endif\nf\n";
    assert_eq!(preprocess(src, &["x"]).unwrap(), "a\nb\nc\nf\n");
    assert_eq!(preprocess(src, &["x", "y"]).unwrap(), "a\nb\nd\nf\n");
    assert_eq!(preprocess(src, &[]).unwrap(), "a\ne\nf\n");
    assert!(preprocess("//#if x\n", &[]).is_err());
    assert!(preprocess("//#endif\n", &[]).is_err());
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
        ("kernel.wgsl", KERNEL_WGSL),
    ] {
        let calls = transcendental_calls(source);
        assert!(calls.is_empty(), "{name} calls {calls:?}");
    }
}
