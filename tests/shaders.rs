//! Every WGSL file and every generated kernel variant parses and validates
//! with naga. Needs no GPU.

use alhazen::kernel::{Output, ReceiverKind, Solver, Variant};
use alhazen::shader::{REFLECTION_WGSL, preprocess, validate_wgsl};

#[test]
fn functions_file_validates_on_its_own() {
    validate_wgsl("reflection.wgsl", REFLECTION_WGSL).unwrap();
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
    assert_eq!(files, ["kernel.wgsl", "reflection.wgsl"]);
}

fn all_variants() -> Vec<Variant> {
    let mut variants = Vec::new();
    for receivers in [
        ReceiverKind::Points,
        ReceiverKind::PlaneGrid,
        ReceiverKind::EnvGrid,
    ] {
        // Every subset of outputs.
        for mask in 1u32..(1 << Output::ALL.len()) {
            let outputs: Vec<Output> = Output::ALL
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, &o)| o)
                .collect();
            for solver in [Solver::Robust, Solver::StoreOnly] {
                variants.push(
                    Variant::new(receivers, &outputs)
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
