//! The paper's stability conditions, Eqs.(46), (47), (57), evaluated for a configuration.
//!
//! The checker reports each condition with its numbers. It is honest about the paper: with Eq.(61)'s
//! gains, λ_min(W) is negative and the first line of Eq.(57) fails by orders of magnitude, although the
//! simulated closed loop is well behaved — the conditions are sufficient, and conservative.

use crate::controller::ControllerConfig;
use crate::model::FjrParams;
use nalgebra::{SMatrix, Vector2};

/// One evaluated condition.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Equation label, e.g. "Eq.(47) at ω = 1".
    pub label: String,
    /// The inequality in words.
    pub statement: String,
    /// Left side, right side and what they are made of.
    pub detail: String,
    /// Whether it holds.
    pub pass: bool,
}

/// Eq.(42): the 8×8 matrix W for n = 2, blocks ordered (q̇, ê_θ, e_o, z).
///
/// W = [[D_q + ωK_d, −K/2, 0, K/2], [−K/2, λ_θ²K_θ, 0, 0], [0, 0, K_θ, K_o/2], [K/2, 0, K_o/2, λ_oK_o]]
/// (the printed "K_q" is K_d, the printed K_e is K_o).
pub fn w_matrix(c: &ControllerConfig, d_q: &Vector2<f64>, omega: f64) -> SMatrix<f64, 8, 8> {
    let g = &c.gains;
    let k = c.stiffness;
    let mut w = SMatrix::<f64, 8, 8>::zeros();
    for i in 0..2 {
        let (a, b, cc, d) = (i, 2 + i, 4 + i, 6 + i);
        w[(a, a)] = d_q[i] + omega * g.k_d[i];
        w[(a, b)] = -k[i] / 2.0;
        w[(b, a)] = -k[i] / 2.0;
        w[(a, d)] = k[i] / 2.0;
        w[(d, a)] = k[i] / 2.0;
        w[(b, b)] = g.lambda_theta.powi(2) * g.k_theta[i];
        w[(cc, cc)] = g.k_theta[i];
        w[(cc, d)] = g.k_o[i] / 2.0;
        w[(d, cc)] = g.k_o[i] / 2.0;
        w[(d, d)] = g.lambda_o * g.k_o[i];
    }
    w
}

fn min2(v: Vector2<f64>) -> f64 {
    v.x.min(v.y)
}
fn max2(v: Vector2<f64>) -> f64 {
    v.x.max(v.y)
}

/// Evaluates Eqs.(46), (47) (at ω = 1 and ω = 0) and (57) for controller `c` on the true plant
/// `plant` (the proof uses the true D_q) starting from link position `q0`.
pub fn check(c: &ControllerConfig, plant: &FjrParams, q0: &Vector2<f64>) -> Vec<Condition> {
    let g = &c.gains;
    let mut out = Vec::new();

    // Eq.(46): α₁ᵢ > η^½(α₂ᵢ + α₃ᵢ) holds for η < η_max = min_i (α₁ᵢ/(α₂ᵢ + α₃ᵢ))²; the proof needs
    // e_q to stay in Ω = {‖e_q‖ ≤ η}, so the check is whether the initial error lies in Ω.
    let eta_i = Vector2::from_fn(|i, _| (g.alpha1[i] / (g.alpha2[i] + g.alpha3[i])).powi(2));
    let eta = min2(eta_i);
    let e0 = (q0 - c.q_d).norm();
    out.push(Condition {
        label: "Eq.(46)".into(),
        statement: "α₁ᵢ > η^½(α₂ᵢ + α₃ᵢ) on Ω = {‖e_q‖ ≤ η}, Ω containing the initial error".into(),
        detail: format!(
            "holds for η < η_max = {eta:.4} rad (joint 1: {:.4}, joint 2: {:.4}); ‖e_q(0)‖ = {e0:.4} rad",
            eta_i.x, eta_i.y
        ),
        pass: e0 < eta,
    });

    // Eq.(47): 2λ_min[W] − 1 > 0.
    for omega in [1.0, 0.0] {
        let w = w_matrix(c, &plant.link_damping, omega);
        let lmin = w.symmetric_eigen().eigenvalues.min();
        out.push(Condition {
            label: format!("Eq.(47) at ω = {omega}"),
            statement: "2 λ_min[W] − 1 > 0 (W of Eq.(42))".into(),
            detail: format!("λ_min[W] = {lmin:.4}, 2λ_min − 1 = {:.4}", 2.0 * lmin - 1.0),
            pass: 2.0 * lmin - 1.0 > 0.0,
        });
    }

    // Eq.(57), with diagonal matrices: λ_min[K_θD_q] = min(K_θᵢd_qi), λ_max[K²] = max kᵢ², etc.
    // The scalar "k_o" of the second line is read as the observer gain K_o (printed K_e, k_e, k_o).
    let l2 = g.lambda_theta.powi(2);
    let kd_min = min2(g.k_theta.component_mul(&plant.link_damping));
    let k2_max = max2(c.stiffness.component_mul(&c.stiffness));
    let ko_min = min2(g.k_o);
    let ko_max = max2(g.k_o);
    let kth_min = min2(g.k_theta);
    let line1_l = l2 * kd_min;
    let line1_r = k2_max / 4.0;
    out.push(Condition {
        label: "Eq.(57) line 1".into(),
        statement: "λ_θ² λ_min[K_θD_q] > λ_max[K²]/4".into(),
        detail: format!("{line1_l:.4} > {line1_r:.4}"),
        pass: line1_l > line1_r,
    });
    let line2_l = ko_min * kth_min;
    let line2_r = ko_max / 4.0;
    out.push(Condition {
        label: "Eq.(57) line 2".into(),
        statement: "k_o λ_min[K_θ] > λ_max[K_o]/4 (k_o read as the observer gain K_o)".into(),
        detail: format!("{line2_l:.4} > {line2_r:.4}"),
        pass: line2_l > line2_r,
    });
    let kk_max = max2(Vector2::from_fn(|i, _| {
        (g.k_theta[i] * c.stiffness[i]).powi(2)
    }));
    let line3_l = ko_min * (g.lambda_o * kth_min - ko_max / 4.0) * (l2 * kd_min - k2_max / 4.0);
    let line3_r = l2 * kk_max / 4.0;
    out.push(Condition {
        label: "Eq.(57) line 3".into(),
        statement: "λ_min[K_o]{λ_oλ_min[K_θ] − λ_max[K_o]/4}{λ_θ²λ_min[K_θD_q] − λ_max[K²]/4} > λ_θ²λ_max[K_θ²K²]/4".into(),
        detail: format!("{line3_l:.4e} > {line3_r:.4e}"),
        pass: line3_l > line3_r,
    });
    out
}

/// The conditions as a printable report.
pub fn report(conds: &[Condition]) -> String {
    let mut s = String::new();
    for c in conds {
        s.push_str(&format!(
            "{} {:<18} {}\n      {}\n",
            if c.pass { "PASS" } else { "FAIL" },
            c.label,
            c.statement,
            c.detail
        ));
    }
    let failed = conds.iter().filter(|c| !c.pass).count();
    s.push_str(&format!(
        "{} of {} conditions hold. The conditions are sufficient, not necessary: a failure means the paper's \
         proof does not cover this configuration, not that the loop is unstable.\n",
        conds.len() - failed,
        conds.len()
    ));
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{controller_config, CONTROLLER_PARAMS};
    use crate::params::ParamSet;

    fn paper() -> ControllerConfig {
        controller_config(&ParamSet::defaults(CONTROLLER_PARAMS)).unwrap()
    }

    #[test]
    fn w_is_symmetric_with_the_printed_blocks() {
        let c = paper();
        let w = w_matrix(&c, &Vector2::new(0.2, 0.2), 1.0);
        assert_eq!(w, w.transpose());
        assert_eq!(w[(0, 0)], 0.2 + 2.0);
        assert_eq!(w[(0, 2)], -50.0);
        assert_eq!(w[(0, 6)], 50.0);
        assert_eq!(w[(2, 2)], 4.0 * 50.0);
        assert_eq!(w[(4, 4)], 50.0);
        assert_eq!(w[(4, 6)], 40.0);
        assert_eq!(w[(6, 6)], 8000.0);
    }

    #[test]
    fn paper_gains_fail_47_and_57_line1_as_the_notes_say() {
        let c = paper();
        let conds = check(&c, &FjrParams::paper(), &Vector2::zeros());
        let by = |l: &str| conds.iter().find(|c| c.label == l).unwrap().clone();
        assert!(!by("Eq.(47) at ω = 1").pass);
        assert!(!by("Eq.(47) at ω = 0").pass);
        // 2²·50·0.2 = 40 against 100²/4 = 2500.
        let l1 = by("Eq.(57) line 1");
        assert!(
            !l1.pass && l1.detail.contains("40.0000 > 2500.0000"),
            "{}",
            l1.detail
        );
        assert!(by("Eq.(57) line 2").pass);
        // η_max = (2.8/3.5)² = 0.64 < ‖(π/4, π/6)‖ = 0.944.
        let e46 = by("Eq.(46)");
        assert!(!e46.pass && e46.detail.contains("0.6400"), "{}", e46.detail);
    }

    #[test]
    fn conditions_can_pass_for_strong_damping_and_stiff_gains() {
        // A configuration built to satisfy (57): heavy link damping relative to K, small K_o.
        let mut c = paper();
        c.stiffness = Vector2::new(1.0, 1.0);
        c.gains.k_theta = Vector2::new(10.0, 10.0);
        c.gains.k_o = Vector2::new(1.0, 1.0);
        let mut plant = FjrParams::paper();
        plant.link_damping = Vector2::new(5.0, 5.0);
        let conds = check(&c, &plant, &c.q_d);
        for l in [
            "Eq.(57) line 1",
            "Eq.(57) line 2",
            "Eq.(57) line 3",
            "Eq.(46)",
        ] {
            let x = conds.iter().find(|x| x.label == l).unwrap();
            assert!(x.pass, "{l}: {}", x.detail);
        }
    }
}
