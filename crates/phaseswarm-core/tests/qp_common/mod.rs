//! Support shared by the QP test files (`qp_oracle.rs`, `qp_bits.rs`), each including it with
//! `#[path = "qp_common/mod.rs"] mod qp_common;`.

use phaseswarm_core::Vec2;
use phaseswarm_core::qp::HalfPlane;
use std::fmt::Write as _;

/// A program as Rust source (`let u_hat = …; let rows = […];`), to paste into a unit test.
pub fn rust_source(u_hat: Vec2, rows: &[HalfPlane]) -> String {
    let mut s = format!(
        "    let u_hat = Vec2::new({:?}, {:?});\n    let rows = [\n",
        u_hat.x, u_hat.y
    );
    for r in rows {
        let _ = writeln!(
            s,
            "        HalfPlane::new(Vec2::new({:?}, {:?}), {:?}),",
            r.a.x, r.a.y, r.b
        );
    }
    s.push_str("    ];\n");
    s
}
