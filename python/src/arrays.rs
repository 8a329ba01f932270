//! numpy ⇄ Rust conversions with shape and finiteness checks (a `ValueError` naming the
//! argument, never a panic).

use crate::value_error;
use numpy::ndarray::{ArrayViewD, Dimension};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use phaseswarm_core::Vec2;
use pyo3::prelude::*;

/// An `n × 2` float64 array of the points `v`.
pub fn vec2_array<'py>(
    py: Python<'py>,
    v: impl ExactSizeIterator<Item = Vec2>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len();
    let mut flat = Vec::with_capacity(2 * n);
    for p in v {
        flat.push(p.x);
        flat.push(p.y);
    }
    PyArray1::from_vec(py, flat).reshape([n, 2])
}

/// A float64 view of any array-like `obj` (numpy arrays of float64 are used as they are; lists,
/// integer arrays and the like go through `numpy.asarray`).
pub fn float_array<'py>(
    obj: &Bound<'py, PyAny>,
    what: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'py, f64>>() {
        return Ok(a);
    }
    let np = obj.py().import("numpy")?;
    let converted = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| value_error(format!("{what}: not an array of numbers ({e})")))?;
    converted
        .extract::<PyReadonlyArrayDyn<'py, f64>>()
        .map_err(|e| value_error(format!("{what}: not an array of numbers ({e})")))
}

/// The shape of `a` written as numpy does, e.g. `(20, 2)`.
pub fn shape_text(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Check that every value of `a` is finite; the error names the first bad index.
pub fn check_finite(a: &ArrayViewD<'_, f64>, what: &str) -> PyResult<()> {
    if let Some((index, v)) = a.indexed_iter().find(|(_, v)| !v.is_finite()) {
        let index: Vec<String> = index.slice().iter().map(|i| i.to_string()).collect();
        return Err(value_error(format!(
            "{what}: the value at index [{}] is {v}; every value must be finite",
            index.join(", ")
        )));
    }
    Ok(())
}

/// The rows of an `n × 2` array-like as points, into `out` (cleared first). `n` is checked
/// when given; every value must be finite.
pub fn read_vec2_rows(
    obj: &Bound<'_, PyAny>,
    what: &str,
    n: Option<usize>,
    out: &mut Vec<Vec2>,
) -> PyResult<()> {
    let a = float_array(obj, what)?;
    let shape = a.shape();
    let ok = shape.len() == 2 && shape[1] == 2 && n.is_none_or(|n| shape[0] == n);
    if !ok {
        let expected = n.map_or("(N, 2)".to_string(), |n| format!("({n}, 2)"));
        return Err(value_error(format!(
            "{what}: expected an array of shape {expected} (one 2-D vector per robot), got shape {}",
            shape_text(shape)
        )));
    }
    out.clear();
    if let Ok(flat) = a.as_slice() {
        out.extend(flat.chunks_exact(2).map(|c| Vec2::new(c[0], c[1])));
    } else {
        let view = a.as_array();
        out.extend((0..shape[0]).map(|i| Vec2::new(view[[i, 0]], view[[i, 1]])));
    }
    if let Some(i) = out.iter().position(|u| !u.is_finite()) {
        return Err(value_error(format!(
            "{what}: row {i} is ({}, {}); every value must be finite",
            out[i].x, out[i].y
        )));
    }
    Ok(())
}
