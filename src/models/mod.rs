//! The FMU models: each binds one plain-Rust model to the export layer through its
//! variable table (the single source of the FMU's interface).

pub mod plant;
pub mod controller;

/// Asserts that the parameters read from a table's start values equal the model's defaults
/// (field by field, numbers to `rtol`), and that every default field has an FMU variable.
#[cfg(test)]
pub(crate) fn assert_table_is_default<T: serde::Serialize>(table: &[crate::fmi2::VarDef], from_table: &T, default: &T, rtol: f64) {
    let a = serde_json::to_value(from_table).unwrap();
    let b = serde_json::to_value(default).unwrap();
    for (k, vb) in b.as_object().unwrap() {
        assert!(table.iter().any(|v| v.name == k), "parameter {k} has no FMU variable");
        let va = &a[k];
        match (va.as_f64(), vb.as_f64()) {
            (Some(x), Some(y)) => assert!((x - y).abs() <= rtol * y.abs().max(1e-300), "{k}: table {x} vs default {y}"),
            _ => assert_eq!(va, vb, "{k}"),
        }
    }
}
