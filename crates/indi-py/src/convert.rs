//! numpy / attribute ↔ nalgebra conversions with shape checks naming the argument.
use nalgebra::{Matrix3, SMatrix, SVector};
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors::shape_error;

/// Reads a float64 array of exactly `shape` from `obj` (numpy array or nested sequence).
fn read_array(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: &[usize],
    out: &mut [f64],
) -> PyResult<()> {
    let arr: PyReadonlyArrayDyn<'_, f64> = match obj.extract() {
        Ok(a) => a,
        Err(_) => {
            // Not a float64 ndarray: let numpy convert (lists, ints), then retry.
            let np = py.import("numpy")?;
            let conv = np.call_method1("asarray", (obj, "float64")).map_err(|e| {
                shape_error(py, name, format!("cannot convert to a float64 array ({e})"))
            })?;
            conv.extract()
                .map_err(|_| shape_error(py, name, "not convertible to float64".into()))?
        }
    };
    if arr.shape() != shape {
        return Err(shape_error(
            py,
            name,
            format!("expected shape {shape:?}, got {:?}", arr.shape()),
        ));
    }
    let view = arr.as_array();
    for (o, v) in out.iter_mut().zip(view.iter()) {
        *o = *v;
    }
    Ok(())
}

/// A length-N vector (row-major order of the array).
pub fn vector<const N: usize>(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<SVector<f64, N>> {
    let mut buf = [0.0; N];
    read_array(py, name, obj, &[N], &mut buf)?;
    Ok(SVector::from_column_slice(&buf))
}

/// A 3×3 matrix given row-major (numpy order).
pub fn matrix3(py: Python<'_>, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Matrix3<f64>> {
    let mut buf = [0.0; 9];
    read_array(py, name, obj, &[3, 3], &mut buf)?;
    Ok(Matrix3::from_row_slice(&buf))
}

/// Attribute `attr` of `obj` as a vector, errors naming `owner.attr`.
pub fn attr_vector<const N: usize>(
    py: Python<'_>,
    owner: &str,
    obj: &Bound<'_, PyAny>,
    attr: &str,
) -> PyResult<SVector<f64, N>> {
    vector::<N>(py, &format!("{owner}.{attr}"), &obj.getattr(attr)?)
}

/// Attribute as f64.
pub fn attr_f64(py: Python<'_>, owner: &str, obj: &Bound<'_, PyAny>, attr: &str) -> PyResult<f64> {
    obj.getattr(attr)?.extract::<f64>().map_err(|_| {
        shape_error(
            py,
            &format!("{owner}.{attr}"),
            "expected a real number".into(),
        )
    })
}

/// A real-number argument `name`: anything Python converts with `float()` but `bool`; else an
/// `ArgumentTypeError` naming the argument and the value.
pub fn real_arg(py: Python<'_>, name: &str, v: &Bound<'_, PyAny>) -> PyResult<f64> {
    let is_bool = v.is_instance_of::<pyo3::types::PyBool>();
    match v.extract::<f64>() {
        Ok(x) if !is_bool => Ok(x),
        _ => Err(crate::errors::type_error(
            py,
            name,
            format!(
                "expected a real number, got {}",
                v.repr().map(|r| r.to_string()).unwrap_or_default()
            ),
        )),
    }
}

/// A numpy 1-D array from a slice.
pub fn to_py1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A numpy 2-D array (row-major, as numpy indexes) from an R×C matrix.
pub fn to_py_matrix<'py, const R: usize, const C: usize>(
    py: Python<'py>,
    m: &SMatrix<f64, R, C>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..R)
        .map(|i| (0..C).map(|j| m[(i, j)]).collect())
        .collect();
    Ok(PyArray2::from_vec2(py, &rows)?)
}
