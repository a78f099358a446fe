//! Property tests of the model and the controller.

use fjr_core::config::{controller_config, CONTROLLER_PARAMS};
use fjr_core::controller::{Controller, Law, Measurement};
use fjr_core::model::FjrParams;
use fjr_core::nalgebra::Vector2;
use fjr_core::params::ParamSet;
use proptest::prelude::*;

fn v2(r: f64) -> impl Strategy<Value = Vector2<f64>> {
    (-r..r, -r..r).prop_map(|(a, b)| Vector2::new(a, b))
}

fn params() -> impl Strategy<Value = FjrParams> {
    (
        0.1..2.0f64,
        0.1..2.0f64,
        0.1..5.0f64,
        0.1..5.0f64,
        0.01..1.0f64,
        0.01..1.0f64,
    )
        .prop_map(|(l1, l2, m1, m2, i1, i2)| {
            let mut p = FjrParams::paper();
            p.link_length = Vector2::new(l1, l2);
            p.com_distance = Vector2::new(l1 * 0.4, l2 * 0.6);
            p.link_mass = Vector2::new(m1, m2);
            p.link_inertia = Vector2::new(i1, i2);
            p
        })
}

proptest! {
    #[test]
    fn inertia_is_symmetric_positive_definite(p in params(), q in v2(10.0)) {
        let m = p.inertia(&q);
        prop_assert_eq!(m.m12, m.m21);
        let eig = m.symmetric_eigen().eigenvalues;
        prop_assert!(eig.min() > 0.0, "eigenvalues {:?}", eig);
    }

    #[test]
    fn gravity_regressor_is_exact_for_any_parameters(p in params(), q in v2(10.0)) {
        let direct = {
            let g = p.gravity;
            let (m1, m2) = (p.link_mass.x, p.link_mass.y);
            let (l1, r1, r2) = (p.link_length.x, p.com_distance.x, p.com_distance.y);
            Vector2::new(m1 * g * r1 * q.x.cos() + m2 * g * (l1 * q.x.cos() + r2 * (q.x + q.y).cos()), m2 * g * r2 * (q.x + q.y).cos())
        };
        prop_assert!((p.gravity_torque(&q) - direct).norm() < 1e-9);
    }

    #[test]
    fn unified_outputs_are_finite_and_within_limits(
        q in v2(3.0), dq in v2(20.0), th in v2(3.0), dth in v2(50.0), f in v2(10.0), steps in 1usize..20,
        limited in any::<bool>(), no_s in any::<bool>(),
    ) {
        let mut p = ParamSet::defaults(CONTROLLER_PARAMS);
        p.set("torque_limit.enabled", &fjr_core::params::ParamValue::Bool(limited)).unwrap();
        let mut cfg = controller_config(&p).unwrap();
        if no_s { cfg.law = Law::UnifiedNoS; }
        let mut c = Controller::new(cfg);
        let m = Measurement { q, dq, theta: th, dtheta: dth, f_e: f };
        for _ in 0..steps {
            let out = c.update(&m);
            prop_assert!(out.tau.iter().all(|t| t.is_finite()), "{:?}", out);
            prop_assert!((0.0..=1.0).contains(&out.terms.omega));
            if limited {
                prop_assert!(out.tau.amax() <= 30.0);
                prop_assert!(out.terms.saturated.iter().zip(out.terms.tau_unsaturated.iter()).all(|(s, u)| *s == (u.abs() > 30.0)));
            }
        }
    }

    #[test]
    fn projection_keeps_observer_inertia_above_estimate_and_floor(
        q in v2(3.0), dq in v2(20.0), th in v2(3.0), dth in v2(50.0), steps in 1usize..200,
    ) {
        let mut cfg = controller_config(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        // Fast adaptation so the estimates actually move within a few steps.
        cfg.gains.gamma_theta = fjr_core::nalgebra::Vector4::new(5.0, 5.0, 5.0, 5.0);
        cfg.gains.gamma_theta_bo = Vector2::new(5.0, 5.0);
        let mut c = Controller::new(cfg);
        for k in 0..steps {
            let s = k as f64 * 0.01;
            c.update(&Measurement { q: q * s.cos(), dq, theta: th, dtheta: dth * s.sin(), f_e: Vector2::zeros() });
            let st = c.state();
            for i in 0..2 {
                prop_assert!(st.p_theta_o[i] >= st.p_theta[i] && st.p_theta_o[i] >= 0.1);
            }
        }
    }

    #[test]
    fn motor_pd_outputs_are_finite_and_within_limits(q in v2(3.0), dq in v2(20.0), th in v2(3.0), dth in v2(50.0)) {
        let mut cfg = controller_config(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap();
        cfg.law = Law::MotorPd;
        let out = Controller::new(cfg).update(&Measurement { q, dq, theta: th, dtheta: dth, f_e: Vector2::zeros() });
        prop_assert!(out.tau.iter().all(|t| t.is_finite() && t.abs() <= 30.0));
    }

    #[test]
    fn weight_factor_decreases_with_force(a in 0.0..10.0f64, b in 0.0..10.0f64) {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let (_, w_lo) = fjr_core::controller::weight_factor(&Vector2::new(lo, 0.0), 2.0, 10.0);
        let (_, w_hi) = fjr_core::controller::weight_factor(&Vector2::new(0.0, hi), 2.0, 10.0);
        prop_assert!(w_hi <= w_lo);
    }
}
