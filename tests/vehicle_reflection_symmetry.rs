//! The truck is symmetric left–right: reflecting the DOFs (tyres 1↔3 and 2↔4 swapped, every
//! lateral displacement, roll and yaw negated) leaves the assembled matrices unchanged.

use gustlimit::model::vehicle::{AssembledSystem, TruckBuilder, TruckDof};
use nalgebra::DMatrix;

/// The reflection as a signed permutation matrix over the truck's DOFs.
fn reflection(system: &AssembledSystem) -> DMatrix<f64> {
    let row = |d: TruckDof| system.index_of(d.dof()).unwrap_or_else(|| panic!("no DOF {d:?}"));
    let n = system.dofs();
    let mut r = DMatrix::zeros(n, n);
    for dof in TruckDof::all() {
        let (other, sign) = dof.mirror();
        r[(row(other), row(dof))] = sign;
    }
    r
}

fn assert_invariant(a: &DMatrix<f64>, r: &DMatrix<f64>, what: &str) {
    let reflected = r.transpose() * a * r;
    let diff = (&reflected - a).amax();
    assert!(diff <= 1e-9 * a.amax(), "{what} changes under reflection by {diff}");
}

#[test]
fn matrices_are_unchanged_by_the_left_right_reflection() {
    for scale in [100.0, 1.0, 0.5] {
        let s = TruckBuilder::new()
            .suspension_scale(scale)
            .build()
            .unwrap()
            .assemble()
            .unwrap();
        let r = reflection(&s);
        // The reflection is a real symmetry, not the identity.
        assert!((&r - DMatrix::identity(s.dofs(), s.dofs())).amax() > 0.5);
        assert_invariant(&s.mass, &r, "M");
        assert_invariant(&s.stiffness, &r, "K");
        assert_invariant(&s.damping, &r, "C");
    }
}

#[test]
fn an_asymmetric_truck_breaks_the_symmetry() {
    // The check can fail: stiffen one corner's vertical spring only.
    let mut v = TruckBuilder::new().build().unwrap();
    v.elements[0].stiffness_n_per_m *= 2.0; // upper vertical spring of corner 1 only
    let s = v.assemble().unwrap();
    let r = reflection(&s);
    let k = r.transpose() * &s.stiffness * &r;
    assert!((&k - &s.stiffness).amax() > 1.0);
}
