//! The exact 2-D QP of Eq. (15) on its own (`project`), and the CBF safety filter of a swarm
//! state (`cbf_filter`), both vectorized over robots.

use crate::arrays::{check_finite, float_array, read_vec2_rows, shape_text, vec2_array};
use crate::scenario::Scenario;
use crate::value_error;
use numpy::{PyArray1, PyUntypedArrayMethods};
use phaseswarm_core::controller::OwnState;
use phaseswarm_core::qp::{self, HalfPlane, QpStatus};
use phaseswarm_core::record::QpTag;
use phaseswarm_core::sense::{Observation, Snapshot};
use phaseswarm_core::{Role, Vec2};
use pyo3::prelude::*;
use pyo3::types::PyList;

/// `(u, status, relaxation)` for Python: arrays when batched, scalars for one problem.
type QpOut<'py> = (Bound<'py, PyAny>, Bound<'py, PyAny>, Bound<'py, PyAny>);

fn status_name(s: QpStatus) -> &'static str {
    QpTag::from(s).name()
}

fn str_array<'py>(py: Python<'py>, names: Vec<&str>) -> PyResult<Bound<'py, PyAny>> {
    py.import("numpy")?
        .call_method1("array", (PyList::new(py, names)?, "<U7"))
}

/// Project each `u_hat[r]` onto `{u : A[r, k] · u ≤ b[r, k] for every k}` exactly.
///
/// Shapes: `u_hat` (R, 2), `A` (R, K, 2), `b` (R, K); or one problem: (2,), (K, 2), (K,).
/// Rows with a zero normal are ignored (pad with them when robots have fewer rows).
#[pyfunction]
#[pyo3(name = "project", signature = (u_hat, a, b))]
pub fn project<'py>(
    py: Python<'py>,
    u_hat: &Bound<'py, PyAny>,
    a: &Bound<'py, PyAny>,
    b: &Bound<'py, PyAny>,
) -> PyResult<QpOut<'py>> {
    let (u, av, bv) = (
        float_array(u_hat, "u_hat")?,
        float_array(a, "A")?,
        float_array(b, "b")?,
    );
    let single = u.ndim() == 1;
    let (us, asz, bsz) = (u.shape().to_vec(), av.shape().to_vec(), bv.shape().to_vec());
    let shapes_ok = if single {
        us == [2] && asz.len() == 2 && asz[1] == 2 && bsz == [asz[0]]
    } else {
        us.len() == 2
            && us[1] == 2
            && asz.len() == 3
            && asz[0] == us[0]
            && asz[2] == 2
            && bsz == [us[0], asz[1]]
    };
    if !shapes_ok {
        return Err(value_error(format!(
            "project: expected u_hat (R, 2), A (R, K, 2), b (R, K) — or (2,), (K, 2), (K,) — got {}, {}, {}",
            shape_text(&us),
            shape_text(&asz),
            shape_text(&bsz)
        )));
    }
    for (arr, what) in [(&u, "u_hat"), (&av, "A"), (&bv, "b")] {
        check_finite(&arr.as_array(), what)?;
    }
    let (r, k) = if single { (1, asz[0]) } else { (us[0], asz[1]) };
    let (u, av, bv) = (u.as_array(), av.as_array(), bv.as_array());
    let u_hats: Vec<Vec2> = u
        .iter()
        .copied()
        .collect::<Vec<_>>()
        .chunks_exact(2)
        .map(|c| Vec2::new(c[0], c[1]))
        .collect();
    let a_flat: Vec<f64> = av.iter().copied().collect();
    let b_flat: Vec<f64> = bv.iter().copied().collect();
    let solutions = py.detach(|| {
        let mut rows = Vec::with_capacity(k);
        (0..r)
            .map(|i| {
                rows.clear();
                rows.extend((0..k).map(|j| {
                    let o = 2 * (i * k + j);
                    HalfPlane::new(Vec2::new(a_flat[o], a_flat[o + 1]), b_flat[i * k + j])
                }));
                qp::solve(u_hats[i], &rows)
            })
            .collect::<Vec<_>>()
    });
    if single {
        let s = solutions[0];
        return Ok((
            PyArray1::from_vec(py, vec![s.u.x, s.u.y]).into_any(),
            status_name(s.status).into_pyobject(py)?.into_any(),
            s.relaxation.into_pyobject(py)?.into_any(),
        ));
    }
    let t: Vec<f64> = solutions.iter().map(|s| s.relaxation).collect();
    Ok((
        vec2_array(py, solutions.iter().map(|s| s.u))?.into_any(),
        str_array(
            py,
            solutions.iter().map(|s| status_name(s.status)).collect(),
        )?,
        PyArray1::from_vec(py, t).into_any(),
    ))
}

/// The CBF safety filter of `scenario` at a swarm state: each robot senses the others and the
/// obstacles within r_v, builds its method's half-planes and projects `u_hat[i]` onto them.
#[pyfunction]
#[pyo3(signature = (scenario, positions, velocities, u_hat))]
pub fn cbf_filter<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    positions: &Bound<'py, PyAny>,
    velocities: &Bound<'py, PyAny>,
    u_hat: &Bound<'py, PyAny>,
) -> PyResult<QpOut<'py>> {
    let s = &scenario.resolved;
    let mut x = Vec::new();
    read_vec2_rows(positions, "positions", None, &mut x)?;
    let n = x.len();
    let (mut v, mut u) = (Vec::new(), Vec::new());
    read_vec2_rows(velocities, "velocities", Some(n), &mut v)?;
    read_vec2_rows(u_hat, "u_hat", Some(n), &mut u)?;
    if n == 0 {
        return Err(value_error("cbf_filter: no robots (positions has 0 rows)"));
    }
    let leader = s.leader.min(n - 1);
    let controller = phaseswarm_core::Controller::for_scenario(s).map_err(|e| {
        crate::scenario::scenario_error(py, &scenario.spec.error_at(&e.key, e.reason))
    })?;
    let sensor = phaseswarm_core::sense::SensorModel {
        visible_range: s.params.visible_range,
        phase_shift: None,
        numerics: controller.numerics,
    };
    let phases = vec![0.0; n];
    let decisions = py.detach(|| {
        let snapshot = Snapshot {
            positions: &x,
            velocities: &v,
            phases: &phases,
            leader,
            leader_heading: Vec2::new(1.0, 0.0),
            obstacles: &s.obstacles,
        };
        let (mut obs, mut rows) = (Observation::default(), Vec::new());
        (0..n)
            .map(|i| {
                sensor.observe(&snapshot, i, &mut obs);
                let role = if i == leader {
                    Role::Leader
                } else {
                    Role::Follower
                };
                let own = OwnState::new(x[i], v[i], 0.0, role).at(i, 0);
                controller.filter(&own, &obs, u[i], &mut rows)
            })
            .collect::<Vec<_>>()
    });
    let t: Vec<f64> = decisions.iter().map(|d| d.relaxation).collect();
    Ok((
        vec2_array(py, decisions.iter().map(|d| d.input))?.into_any(),
        str_array(py, decisions.iter().map(|d| d.qp.name()).collect())?,
        PyArray1::from_vec(py, t).into_any(),
    ))
}
