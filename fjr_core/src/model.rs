//! The 2-link flexible joint robot of the paper (Spong model), Eqs.(1), (2), (3), (59) and Table 1.
//!
//! Angles are measured from the horizontal x axis of the base frame; gravity acts along −y, in the
//! plane of motion, as Eq.(59)'s g(q) implies. Link i has length lᵢ, its centre of mass at distance rᵢ
//! from joint i, mass mᵢ and inertia Iᵢ about its centre of mass.

use nalgebra::{Matrix2, Matrix2x3, Vector2, Vector3};

/// Physical parameters of the 2-link FJR (the "true" plant, or what a controller believes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FjrParams {
    /// Link lengths l₁, l₂ \[m\] (Table 1: 0.5, 0.5).
    pub link_length: Vector2<f64>,
    /// Distances r₁, r₂ from joint to link centre of mass \[m\] (Table 1: 0.2, 0.2).
    pub com_distance: Vector2<f64>,
    /// Link masses m₁, m₂ \[kg\] (Table 1: 2, 2).
    pub link_mass: Vector2<f64>,
    /// Link inertias I₁, I₂ about the centre of mass \[kg·m²\] (Table 1: 0.5, 0.5).
    pub link_inertia: Vector2<f64>,
    /// Link-side viscous friction d_q1, d_q2 \[N·m·s/rad\] (Table 1: 0.2, 0.2).
    pub link_damping: Vector2<f64>,
    /// Joint stiffness k₁, k₂ \[N·m/rad\] (Table 1: 100, 100).
    pub stiffness: Vector2<f64>,
    /// Motor (rotor, reflected) inertias B₁, B₂ \[kg·m²\] (Table 1: 1.5, 1.5).
    pub motor_inertia: Vector2<f64>,
    /// Motor-side viscous friction d_θ1, d_θ2 \[N·m·s/rad\] (Table 1: 0.2, 0.2).
    pub motor_damping: Vector2<f64>,
    /// Gravitational acceleration \[m/s²\] (9.81).
    pub gravity: f64,
}

impl FjrParams {
    /// Table 1 of the paper with g = 9.81 m/s².
    pub fn paper() -> Self {
        Self {
            link_length: Vector2::new(0.5, 0.5),
            com_distance: Vector2::new(0.2, 0.2),
            link_mass: Vector2::new(2.0, 2.0),
            link_inertia: Vector2::new(0.5, 0.5),
            link_damping: Vector2::new(0.2, 0.2),
            stiffness: Vector2::new(100.0, 100.0),
            motor_inertia: Vector2::new(1.5, 1.5),
            motor_damping: Vector2::new(0.2, 0.2),
            gravity: 9.81,
        }
    }

    /// Eq.(59): link-side inertia matrix M(q), symmetric positive definite.
    ///
    /// M₁₁ = m₁r₁² + m₂(l₁² + r₂² + 2l₁r₂cos q₂) + I₁ + I₂,
    /// M₁₂ = M₂₁ = m₂(r₂² + l₁r₂cos q₂) + I₂, M₂₂ = m₂r₂² + I₂.
    pub fn inertia(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        self.inertia_at(q.y.cos())
    }

    /// [`FjrParams::inertia`] from c₂ = cos q₂.
    fn inertia_at(&self, c2: f64) -> Matrix2<f64> {
        self.dynamics().inertia_at(c2)
    }

    /// Eq.(59): Coriolis and centripetal torque C(q, q̇)q̇.
    ///
    /// With h = m₂l₁r₂ sin q₂ the paper's C gives C q̇ = (−2h q̇₁q̇₂ − h q̇₂², h q̇₁²), the same vector as
    /// the Christoffel form (the paper's C is not the skew-symmetric choice, but only C q̇ enters (1)).
    pub fn coriolis(&self, q: &Vector2<f64>, dq: &Vector2<f64>) -> Vector2<f64> {
        self.coriolis_at(q.y.sin(), dq)
    }

    /// [`FjrParams::coriolis`] from s₂ = sin q₂.
    fn coriolis_at(&self, s2: f64, dq: &Vector2<f64>) -> Vector2<f64> {
        self.dynamics().coriolis_at(s2, dq)
    }

    /// Eq.(59): gravity torque g(q), from the sines and cosines of [`Trig`] (the bits the plant's
    /// [`FjrParams::derivative`] uses, so that θ = q + K⁻¹g(q) holds the links as the plant sees it).
    pub fn gravity_torque(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let t = Trig::new(q);
        gravity_regressor_at(t.c1, t.c12) * self.gravity_parameters()
    }

    /// Eq.(3): the true gravity parameters p_q = ((m₁r₁ + m₂l₁)g, m₂r₂g, m₂r₂g) such that
    /// g(q) = Y_q(q) p_q with [`gravity_regressor`].
    pub fn gravity_parameters(&self) -> Vector3<f64> {
        let g = self.gravity;
        let (m1, m2) = (self.link_mass.x, self.link_mass.y);
        let a = (m1 * self.com_distance.x + m2 * self.link_length.x) * g;
        let b = m2 * self.com_distance.y * g;
        Vector3::new(a, b, b)
    }

    /// Eq.(4): the true motor-side parameters p_θ = (B₁, B₂, d_θ1, d_θ2).
    pub fn motor_parameters(&self) -> nalgebra::Vector4<f64> {
        nalgebra::Vector4::new(
            self.motor_inertia.x,
            self.motor_inertia.y,
            self.motor_damping.x,
            self.motor_damping.y,
        )
    }

    /// Planar Jacobian J(q) of the tip of link 2 (position (l₁c₁ + l₂c₁₂, l₁s₁ + l₂s₁₂)).
    pub fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
        self.jacobian_at(&Trig::new(q))
    }

    /// [`FjrParams::jacobian`] from the state's sines and cosines.
    pub fn jacobian_at(&self, t: &Trig) -> Matrix2<f64> {
        let (l1, l2) = (self.link_length.x, self.link_length.y);
        let (s1, c1, s12, c12) = (t.s1, t.c1, t.s12, t.c12);
        Matrix2::new(-l1 * s1 - l2 * s12, -l2 * s12, l1 * c1 + l2 * c12, l2 * c12)
    }

    /// Forward kinematics: tip position in the base frame \[m\].
    pub fn tip_position(&self, q: &Vector2<f64>) -> Vector2<f64> {
        let (l1, l2) = (self.link_length.x, self.link_length.y);
        Vector2::new(
            l1 * q.x.cos() + l2 * (q.x + q.y).cos(),
            l1 * q.x.sin() + l2 * (q.x + q.y).sin(),
        )
    }

    /// τ_e = Jᵀ(q) f_e: joint torque of a force f_e at the tip (Section 1).
    pub fn external_torque(&self, q: &Vector2<f64>, f_e: &Vector2<f64>) -> Vector2<f64> {
        self.jacobian(q).transpose() * f_e
    }

    /// Motor positions that hold the links still at `q` against gravity: θ = q + K⁻¹g(q).
    pub fn equilibrium_motor_position(&self, q: &Vector2<f64>) -> Vector2<f64> {
        q + self.gravity_torque(q).component_div(&self.stiffness)
    }

    /// Spring torque K(θ − q) transmitted by the joints.
    pub fn spring_torque(&self, q: &Vector2<f64>, theta: &Vector2<f64>) -> Vector2<f64> {
        self.stiffness.component_mul(&(theta - q))
    }
}

/// Eq.(3): gravity regressor Y_q(q) for Eq.(59)'s g(q) (the paper does not print it).
///
/// Y_q = [[cos q₁, cos(q₁+q₂), 0], [0, 0, cos(q₁+q₂)]]; three parameters, matching Γ_q's three entries
/// in Eq.(61). The second and third parameters are both m₂r₂g: the paper's 3-parameter form
/// lets the adaptation treat the two joints' share of link 2's weight independently.
pub fn gravity_regressor(q: &Vector2<f64>) -> Matrix2x3<f64> {
    gravity_regressor_at(q.x.cos(), (q.x + q.y).cos())
}

/// [`gravity_regressor`] from c₁ = cos q₁ and c₁₂ = cos(q₁ + q₂).
fn gravity_regressor_at(c1: f64, c12: f64) -> Matrix2x3<f64> {
    Matrix2x3::new(c1, c12, 0.0, 0.0, 0.0, c12)
}

/// The sines and cosines of q₁, q₂ and q₁ + q₂ that M(q), C(q, q̇)q̇, g(q) (Eq.(59)) and J(q) use,
/// computed once per state: the plant's RK4 evaluates them at every stage, and the trigonometric
/// functions were most of a simulation's time (`sincos` was 45 % of a sweep run's instructions
/// with three per state).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trig {
    /// sin q₁.
    pub s1: f64,
    /// cos q₁.
    pub c1: f64,
    /// sin q₂.
    pub s2: f64,
    /// cos q₂.
    pub c2: f64,
    /// sin(q₁ + q₂).
    pub s12: f64,
    /// cos(q₁ + q₂).
    pub c12: f64,
}

impl Trig {
    /// The sines and cosines at link position `q`: two `sin_cos`, and those of q₁ + q₂ from them
    /// by the angle-addition identities
    ///
    /// sin(q₁+q₂) = s₁c₂ + c₁s₂,   cos(q₁+q₂) = c₁c₂ − s₁s₂,
    ///
    /// exact in real arithmetic; in floating point within a few units in the last place of
    /// `(q₁ + q₂).sin_cos()` (which rounds q₁ + q₂ first), at two thirds of the cost. g(q) of
    /// Eq.(59) and J(q) take c₁₂ and s₁₂ from here.
    pub fn new(q: &Vector2<f64>) -> Self {
        let (s1, c1) = q.x.sin_cos();
        let (s2, c2) = q.y.sin_cos();
        let (s12, c12) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
        Self {
            s1,
            c1,
            s2,
            c2,
            s12,
            c12,
        }
    }
}

/// State of the FJR: link side (q, q̇) and motor side (θ, θ̇) \[rad, rad/s\].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FjrState {
    /// Link positions q.
    pub q: Vector2<f64>,
    /// Link velocities q̇.
    pub dq: Vector2<f64>,
    /// Motor positions θ (reflected through the gear, in link units).
    pub theta: Vector2<f64>,
    /// Motor velocities θ̇.
    pub dtheta: Vector2<f64>,
}

impl FjrState {
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        // The eight values written out: the chained iterators were not unrolled (the offline
        // loop checks every period).
        [
            self.q.x,
            self.q.y,
            self.dq.x,
            self.dq.y,
            self.theta.x,
            self.theta.y,
            self.dtheta.x,
            self.dtheta.y,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    /// `self + h·d`, the RK4 stage combination.
    #[inline]
    pub fn add_scaled(&self, d: &FjrState, h: f64) -> FjrState {
        FjrState {
            q: self.q + d.q * h,
            dq: self.dq + d.dq * h,
            theta: self.theta + d.theta * h,
            dtheta: self.dtheta + d.dtheta * h,
        }
    }
}

impl crate::integrator::OdeState for FjrState {
    #[inline]
    fn add_scaled(&self, d: &Self, h: f64) -> Self {
        FjrState::add_scaled(self, d, h)
    }
}

impl FjrParams {
    /// Eqs.(1)–(2): the state derivative for motor torque τ and external joint torque τ_ext
    /// (τ_e of the tip force plus any joint-limit torque):
    ///
    /// M(q)q̈ = K(θ−q) + τ_ext − C(q,q̇)q̇ − D_q q̇ − g(q),   B θ̈ = τ − D_θ θ̇ − K(θ−q).
    pub fn derivative(&self, x: &FjrState, tau: &Vector2<f64>, tau_ext: &Vector2<f64>) -> FjrState {
        self.dynamics()
            .derivative_at(&Trig::new(&x.q), x, tau, tau_ext)
    }

    /// The coefficients of Eqs.(1), (2) and (59) that do not depend on the state, computed once
    /// (a [`crate::plant::Plant`] keeps them for its RK4 stages).
    pub fn dynamics(&self) -> Dynamics {
        let (l1, r1, r2) = (self.link_length.x, self.com_distance.x, self.com_distance.y);
        let (m1, m2) = (self.link_mass.x, self.link_mass.y);
        let (i1, i2) = (self.link_inertia.x, self.link_inertia.y);
        Dynamics {
            m1r1r1: m1 * r1 * r1,
            l1l1_r2r2: l1 * l1 + r2 * r2,
            two_l1r2: 2.0 * l1 * r2,
            r2r2: r2 * r2,
            l1r2: l1 * r2,
            m2,
            i1,
            i2,
            m22: m2 * r2 * r2 + i2,
            m2l1r2: m2 * l1 * r2,
            p_q: self.gravity_parameters(),
            stiffness: self.stiffness,
            link_damping: self.link_damping,
            motor_inertia: self.motor_inertia,
            motor_damping: self.motor_damping,
        }
    }
}

/// Eqs.(1), (2) and (59) with their state-independent coefficients evaluated once
/// ([`FjrParams::dynamics`]): M(q), C(q, q̇)q̇ and g(q) then cost a few multiplications by cos q₂,
/// sin q₂, cos q₁ and cos(q₁ + q₂) per RK4 stage. Every coefficient is the subexpression of the
/// formula it comes from, evaluated in the same order (M₁₁ = ((m₁r₁r₁ + m₂((l₁l₁ + r₂r₂) +
/// (2l₁r₂)c₂)) + I₁) + I₂, …), so the results are the same bits as evaluating each formula whole.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Dynamics {
    m1r1r1: f64,
    l1l1_r2r2: f64,
    two_l1r2: f64,
    r2r2: f64,
    l1r2: f64,
    m2: f64,
    i1: f64,
    i2: f64,
    m22: f64,
    m2l1r2: f64,
    p_q: Vector3<f64>,
    stiffness: Vector2<f64>,
    link_damping: Vector2<f64>,
    motor_inertia: Vector2<f64>,
    motor_damping: Vector2<f64>,
}

impl Dynamics {
    /// Eq.(59): M(q) from c₂ = cos q₂ ([`FjrParams::inertia`]):
    /// M₁₁ = m₁r₁² + m₂(l₁² + r₂² + 2l₁r₂c₂) + I₁ + I₂, M₁₂ = M₂₁ = m₂(r₂² + l₁r₂c₂) + I₂,
    /// M₂₂ = m₂r₂² + I₂.
    #[inline]
    pub fn inertia_at(&self, c2: f64) -> Matrix2<f64> {
        let m11 = self.m1r1r1 + self.m2 * (self.l1l1_r2r2 + self.two_l1r2 * c2) + self.i1 + self.i2;
        let m12 = self.m2 * (self.r2r2 + self.l1r2 * c2) + self.i2;
        Matrix2::new(m11, m12, m12, self.m22)
    }

    /// Eq.(59): C(q, q̇)q̇ from s₂ = sin q₂ ([`FjrParams::coriolis`]): with h = m₂l₁r₂ s₂,
    /// C q̇ = (−2h q̇₁q̇₂ − h q̇₂², h q̇₁²).
    #[inline]
    pub fn coriolis_at(&self, s2: f64, dq: &Vector2<f64>) -> Vector2<f64> {
        let h = self.m2l1r2 * s2;
        Vector2::new(-2.0 * h * dq.x * dq.y - h * dq.y * dq.y, h * dq.x * dq.x)
    }

    /// Eqs.(1)–(2) ([`FjrParams::derivative`]): the state derivative for motor torque τ and
    /// external joint torque τ_ext at a state whose sines and cosines are `t`:
    ///
    /// M(q)q̈ = K(θ−q) + τ_ext − C(q,q̇)q̇ − D_q q̇ − g(q),   B θ̈ = τ − D_θ θ̇ − K(θ−q).
    #[inline]
    pub fn derivative_at(
        &self,
        t: &Trig,
        x: &FjrState,
        tau: &Vector2<f64>,
        tau_ext: &Vector2<f64>,
    ) -> FjrState {
        let spring = self.stiffness.component_mul(&(x.theta - x.q));
        let rhs = spring + tau_ext
            - self.coriolis_at(t.s2, &x.dq)
            - self.link_damping.component_mul(&x.dq)
            - gravity_regressor_at(t.c1, t.c12) * self.p_q;
        // M(q) is SPD with a closed-form 2×2 inverse; avoid a general solver on the hot path.
        let m = self.inertia_at(t.c2);
        let det = m.m11 * m.m22 - m.m12 * m.m21;
        let ddq = Vector2::new(
            (m.m22 * rhs.x - m.m12 * rhs.y) / det,
            (m.m11 * rhs.y - m.m21 * rhs.x) / det,
        );
        let ddtheta = (tau - self.motor_damping.component_mul(&x.dtheta) - spring)
            .component_div(&self.motor_inertia);
        FjrState {
            q: x.dq,
            dq: ddq,
            theta: x.dtheta,
            dtheta: ddtheta,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_matches_hand_calculation_at_q2_zero() {
        let p = FjrParams::paper();
        let m = p.inertia(&Vector2::new(0.3, 0.0));
        // m1 r1² + m2 (l1² + r2² + 2 l1 r2) + I1 + I2 = 0.08 + 2(0.25+0.04+0.2) + 1.0 = 2.06
        assert!((m.m11 - 2.06).abs() < 1e-12);
        // m2 (r2² + l1 r2) + I2 = 2(0.04 + 0.1) + 0.5 = 0.78
        assert!((m.m12 - 0.78).abs() < 1e-12 && (m.m21 - 0.78).abs() < 1e-12);
        // m2 r2² + I2 = 0.08 + 0.5 = 0.58
        assert!((m.m22 - 0.58).abs() < 1e-12);
    }

    #[test]
    fn gravity_matches_eq59_and_regressor() {
        let p = FjrParams::paper();
        let q = Vector2::new(0.4, -1.1);
        let g = p.gravity_torque(&q);
        let (c1, c12) = (q.x.cos(), (q.x + q.y).cos());
        let g1 = 2.0 * 9.81 * 0.2 * c1 + 2.0 * 9.81 * (0.5 * c1 + 0.2 * c12);
        let g2 = 2.0 * 9.81 * 0.2 * c12;
        assert!((g.x - g1).abs() < 1e-12 && (g.y - g2).abs() < 1e-12);
        // horizontal arm: g1 = (m1 r1 + m2 l1 + m2 r2) g = (0.4 + 1 + 0.4) 9.81
        let g0 = p.gravity_torque(&Vector2::zeros());
        assert!((g0.x - 1.8 * 9.81).abs() < 1e-12);
    }

    #[test]
    fn coriolis_matches_paper_matrix_times_velocity() {
        let p = FjrParams::paper();
        let (q, dq): (Vector2<f64>, Vector2<f64>) =
            (Vector2::new(0.2, 0.9), Vector2::new(-1.3, 2.1));
        let h: f64 = 2.0 * 0.5 * 0.2 * q.y.sin();
        let c = Matrix2::new(-2.0 * h * dq.y, -h * dq.y, h * dq.x, 0.0);
        assert!((p.coriolis(&q, &dq) - c * dq).norm() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_difference_of_kinematics() {
        let p = FjrParams::paper();
        let q = Vector2::new(0.7, 0.5);
        let j = p.jacobian(&q);
        let h = 1e-6;
        for k in 0..2 {
            let mut dq = Vector2::zeros();
            dq[k] = h;
            let col = (p.tip_position(&(q + dq)) - p.tip_position(&(q - dq))) / (2.0 * h);
            assert!((col - j.column(k)).norm() < 1e-8);
        }
    }

    /// The angle-addition identities of `Trig::new` against `(q₁ + q₂).sin_cos()`: within a few
    /// units in the last place (the direct form rounds q₁ + q₂ first, an error of up to half an
    /// ulp of the sum, 9e-16 at |q₁ + q₂| ≈ 6), and exact where the identity has exact terms.
    #[test]
    fn trig_of_the_sum_agrees_with_the_direct_functions() {
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            let a = k as f64 * 0.013;
            let q = Vector2::new(3.1 * (1.7 * a).sin(), 2.9 * (0.9 * a + 0.4).cos());
            let t = Trig::new(&q);
            let (s, c) = (q.x + q.y).sin_cos();
            worst = worst.max((t.s12 - s).abs()).max((t.c12 - c).abs());
            assert_eq!((t.s1, t.c1), q.x.sin_cos());
            assert_eq!((t.s2, t.c2), q.y.sin_cos());
        }
        assert!(worst < 4e-15, "worst difference {worst:e}");
        assert!(worst > 0.0, "the identities round differently somewhere");
        let zero = Trig::new(&Vector2::zeros());
        assert_eq!((zero.s12, zero.c12), (0.0, 1.0));
    }

    /// `Dynamics` evaluates Eq.(59) from coefficients computed once; the result must be the bits
    /// of each formula written whole, for parameters other than the paper's too.
    #[test]
    fn precomputed_coefficients_give_the_whole_formulas_bits() {
        for k in 0..300 {
            let a = k as f64 * 0.61;
            let mut p = FjrParams::paper();
            p.link_length = Vector2::new(0.3 + 0.2 * a.sin().abs(), 0.7);
            p.com_distance = Vector2::new(0.11 + 0.1 * (1.3 * a).cos().abs(), 0.17 + 0.01 * a);
            p.link_mass = Vector2::new(1.0 + a.cos().abs(), 2.3 + 0.1 * a);
            p.link_inertia = Vector2::new(0.41, 0.5 + 0.001 * a);
            let (q, dq) = (
                Vector2::new(a.cos(), 3.0 * (0.7 * a).sin()),
                Vector2::new(1.0 - 0.01 * a, a.sin()),
            );
            let (l1, r1, r2) = (p.link_length.x, p.com_distance.x, p.com_distance.y);
            let (m1, m2) = (p.link_mass.x, p.link_mass.y);
            let (i1, i2) = (p.link_inertia.x, p.link_inertia.y);
            let (s2, c2) = q.y.sin_cos();
            let m11 = m1 * r1 * r1 + m2 * (l1 * l1 + r2 * r2 + 2.0 * l1 * r2 * c2) + i1 + i2;
            let m12 = m2 * (r2 * r2 + l1 * r2 * c2) + i2;
            let m22 = m2 * r2 * r2 + i2;
            assert_eq!(p.inertia(&q), Matrix2::new(m11, m12, m12, m22));
            let h = m2 * l1 * r2 * s2;
            let c = Vector2::new(-2.0 * h * dq.x * dq.y - h * dq.y * dq.y, h * dq.x * dq.x);
            assert_eq!(p.coriolis(&q, &dq), c);
        }
    }

    #[test]
    fn equilibrium_is_at_rest() {
        let p = FjrParams::paper();
        let q = Vector2::new(0.0, 0.0);
        let x = FjrState {
            q,
            dq: Vector2::zeros(),
            theta: p.equilibrium_motor_position(&q),
            dtheta: Vector2::zeros(),
        };
        let tau = p.spring_torque(&x.q, &x.theta); // motor torque balancing the spring
        let d = p.derivative(&x, &tau, &Vector2::zeros());
        assert!(d.dq.norm() < 1e-12 && d.dtheta.norm() < 1e-12);
    }

    #[test]
    fn skew_symmetry_energy_balance() {
        // Property 2 implies d/dt(½q̇ᵀMq̇) = q̇ᵀ(τ_link − g − D_q q̇) for the Coriolis term as printed:
        // q̇ᵀ(½Ṁ − (Cq̇ contribution)) = 0 ⇒ q̇ᵀ C q̇ = ½ q̇ᵀ Ṁ q̇.
        let p = FjrParams::paper();
        let (q, dq) = (Vector2::new(0.3, 1.2), Vector2::new(0.8, -1.7));
        let h = 1e-6;
        let mdot = (p.inertia(&(q + dq * h)) - p.inertia(&(q - dq * h))) / (2.0 * h);
        let lhs = dq.dot(&p.coriolis(&q, &dq));
        let rhs = 0.5 * dq.dot(&(mdot * dq));
        assert!((lhs - rhs).abs() < 1e-7, "{lhs} vs {rhs}");
    }
}
