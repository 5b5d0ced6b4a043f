//! The schemes and the step control on small ODEs with exact solutions (milliseconds).
//!
//! - Fixed steps (tolerance so loose that every step is accepted, `initial_step = max_step
//!   = h`, `h = 2^-k` so that output times are hit exactly): the global error at `t = 1`
//!   converges at order 3 for Bogacki-Shampine and 2 for ROS2, with the exact `J`, with
//!   `J = 0`, with a wrong `J` and with a `J` never refreshed (the W-method property).
//! - The embedded estimates: the local error estimate of one step scales as `h^3` (BS3(2))
//!   and `h^2` (ROS2), the powers the controller uses ([`Stepper::error_power`]).
//! - Step control on a stiff problem: ROS2 and ROS34PW2 step by accuracy, the explicit
//!   scheme by its stability bound.
//! - ROS34PW2: order 3 for any `J` as ROS2 is of order 2, and its tableau satisfies the
//!   W-method order conditions to order 3.
//! - An interrupted explicit run continued from its [`Resume`] repeats the uninterrupted
//!   run bit for bit.

use super::schemes::{self, Attempt, StepContext, Stepper};
use super::*;
use crate::linalg::dense::DenseLu;

/// `dy/dt = rate(y)` with the linearisation `jacobian(y)` (row-major, possibly wrong on
/// purpose: ROS2 must keep its order for any `J`).
struct Ode {
    rate: fn(&[f64]) -> Vec<f64>,
    jacobian: fn(&[f64]) -> Vec<f64>,
    /// The initial value at `t = 0` and the exact solution from it.
    y0: &'static [f64],
    exact: fn(f64) -> Vec<f64>,
    /// An invariant with its gradient, standing for the volume (`None`: no volume).
    volume: Option<fn(&[f64]) -> (f64, Vec<f64>)>,
    /// A second invariant standing for the area (`None`: no area).
    area: Option<fn(&[f64]) -> (f64, Vec<f64>)>,
}

/// The rotation with the linearisation `jacobian`.
fn rotation_ode(jacobian: fn(&[f64]) -> Vec<f64>) -> Ode {
    Ode {
        rate: rotation,
        jacobian,
        y0: &[1.0, 0.0],
        exact: rotation_exact,
        volume: None,
        area: None,
    }
}

/// The Riccati equation with its exact linearisation.
fn riccati_ode() -> Ode {
    Ode {
        rate: riccati,
        jacobian: riccati_j,
        y0: &[1.0],
        exact: riccati_exact,
        volume: None,
        area: None,
    }
}

struct OdeRate(Vec<f64>);

struct DenseJ {
    n: usize,
    j: Vec<f64>,
}

impl Rate for OdeRate {
    fn rate(&self) -> &[f64] {
        &self.0
    }
    fn max_speed(&self) -> f64 {
        self.0.iter().map(|v| v.abs()).fold(0.0, f64::max)
    }
}

impl Jacobian for DenseJ {
    type Factor = DenseLu;
    fn factor(&self, c: f64) -> DenseLu {
        let n = self.n;
        let w: Vec<f64> = (0..n * n)
            .map(|k| f64::from(u8::from(k / n == k % n)) - c * self.j[k])
            .collect();
        DenseLu::from_row_major(n, &w)
    }
}

impl Solve for DenseLu {
    fn solve(&self, b: &[f64]) -> Vec<f64> {
        DenseLu::solve(self, b)
    }
}

impl System for Ode {
    type State = Vec<f64>;
    type Evaluation = OdeRate;
    type Jacobian = DenseJ;

    fn flatten(&self, state: &Vec<f64>) -> Vec<f64> {
        state.clone()
    }
    fn unflatten(&self, y: &[f64]) -> Result<Vec<f64>, ModelError> {
        Ok(y.to_vec())
    }
    fn evaluate(&self, y: &Vec<f64>, _: Option<&DenseJ>, _: bool) -> Result<OdeRate, ModelError> {
        Ok(OdeRate((self.rate)(y)))
    }
    fn linearize(&self, y: &Vec<f64>, _: &mut OdeRate) -> Result<DenseJ, ModelError> {
        Ok(DenseJ {
            n: y.len(),
            j: (self.jacobian)(y),
        })
    }
    fn displacement_length(&self, _: &Vec<f64>) -> f64 {
        f64::INFINITY
    }
    fn area_volume(&self, y: &Vec<f64>) -> Result<Option<(f64, f64)>, ModelError> {
        Ok(self.volume.map(|v| (1.0, v(y).0)))
    }
    fn volume_gradient(&self, y: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ModelError> {
        Ok(self.volume.map(|v| v(y)))
    }
    fn area_gradient(&self, y: &[f64]) -> Result<Option<(f64, Vec<f64>)>, ModelError> {
        Ok(self.area.map(|a| a(y)))
    }
    fn component_name(&self, _: usize) -> &'static str {
        "y"
    }
}

/// `u' = v, v' = -u` from `(1, 0)`: `(cos t, -sin t)`.
fn rotation(y: &[f64]) -> Vec<f64> {
    vec![y[1], -y[0]]
}
fn rotation_j(_: &[f64]) -> Vec<f64> {
    vec![0.0, 1.0, -1.0, 0.0]
}
fn rotation_exact(t: f64) -> Vec<f64> {
    vec![t.cos(), -t.sin()]
}

/// `y' = -y^2` from `1`: `1/(1 + t)`.
fn riccati(y: &[f64]) -> Vec<f64> {
    vec![-y[0] * y[0]]
}
fn riccati_j(y: &[f64]) -> Vec<f64> {
    vec![-2.0 * y[0]]
}
fn riccati_exact(t: f64) -> Vec<f64> {
    vec![1.0 / (1.0 + t)]
}

fn zero_j(y: &[f64]) -> Vec<f64> {
    vec![0.0; y.len() * y.len()]
}
/// A wrong `J` for the rotation: twice the true one, and transposed.
fn rotation_wrong_j(_: &[f64]) -> Vec<f64> {
    vec![0.0, -2.0, 2.0, 0.0]
}

/// `u' = -k (u - cos s), s' = 1` from `(1, 0)`, `k = STIFF_K`: a stiff relaxation onto a
/// slow forcing; `u = (k^2 cos t + k sin t)/(k^2 + 1) + e^{-k t}/(k^2 + 1)`.
const STIFF_K: f64 = 1e4;
fn stiff(y: &[f64]) -> Vec<f64> {
    vec![-STIFF_K * (y[0] - y[1].cos()), 1.0]
}
fn stiff_j(y: &[f64]) -> Vec<f64> {
    vec![-STIFF_K, -STIFF_K * y[1].sin(), 0.0, 0.0]
}
fn stiff_exact(t: f64) -> Vec<f64> {
    let k = STIFF_K;
    let d = k * k + 1.0;
    vec![(k * k * t.cos() + k * t.sin() + (-k * t).exp()) / d, t]
}

/// Steps of exactly `h` (every step accepted).
fn fixed(h: f64, scheme: Scheme, jacobian_every: usize) -> StepParams {
    StepParams {
        initial_step: h,
        max_step: h,
        min_step: h,
        tolerance: 1e300,
        scheme,
        jacobian_every,
        ..StepParams::default()
    }
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// The global errors at `t = 1` with steps `2^-k`, `k` in `levels`, and the observed orders
/// `log2(e(h) / e(h/2))`.
fn orders(ode: &Ode, scheme: Scheme, jacobian_every: usize) -> (Vec<f64>, Vec<f64>) {
    orders_of(ode, |h| fixed(h, scheme, jacobian_every))
}

/// [`orders`] with the parameters `params(h)` of each step size `h`.
fn orders_of(ode: &Ode, params: impl Fn(f64) -> StepParams) -> (Vec<f64>, Vec<f64>) {
    let errors: Vec<f64> = (3..=7)
        .map(|k| {
            let h = 0.5f64.powi(k);
            let p = params(h);
            let (y, stats) =
                integrate(ode, ode.y0.to_vec(), 0.0, 1.0, &[], &p, |_| true).expect("the run ends");
            assert_eq!(stats.accepted, 1 << k, "h = {h}: fixed steps");
            assert_eq!(stats.rejected, 0);
            // At a fixed step `W` is factorised once per `J` and reused until the next.
            let factorizations = match p.scheme {
                Scheme::LinearlyImplicit | Scheme::Ros34pw2 => stats.jacobians,
                Scheme::Explicit => 0,
            };
            assert_eq!(stats.factorizations, factorizations, "h = {h}: {stats:?}");
            max_diff(&y, &(ode.exact)(1.0))
        })
        .collect();
    let rates = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    (errors, rates)
}

fn assert_order(name: &str, (errors, rates): (Vec<f64>, Vec<f64>), order: f64) {
    eprintln!("{name}: errors {errors:?}, observed orders {rates:.3?}");
    let last = rates.last().copied().unwrap();
    assert!(
        (last - order).abs() < 0.1,
        "{name}: observed order {last:.3} at the finest steps, expected {order}"
    );
}

#[test]
fn bogacki_shampine_converges_at_order_three() {
    let ex = Scheme::Explicit;
    let rotation = rotation_ode(rotation_j);
    assert_order("BS3 rotation", orders(&rotation, ex, 1), 3.0);
    assert_order("BS3 riccati", orders(&riccati_ode(), ex, 1), 3.0);
}

/// The W-method property: `scheme` converges at `order` with the exact `J`, `J = 0`, a
/// wrong `J`, and a `J` refreshed every 4 steps or never.
fn assert_order_for_any_jacobian(scheme: Scheme, name: &str, order: f64) {
    let cases = [
        ("rotation, exact J", rotation_ode(rotation_j), 1),
        ("rotation, J = 0", rotation_ode(zero_j), 1),
        ("rotation, wrong J", rotation_ode(rotation_wrong_j), 1),
        ("riccati, exact J", riccati_ode(), 1),
        ("riccati, J every 4 steps", riccati_ode(), 4),
        ("riccati, J of y0 only", riccati_ode(), usize::MAX),
    ];
    for (case, ode, every) in cases {
        assert_order(
            &format!("{name} {case}"),
            orders(&ode, scheme, every),
            order,
        );
    }
}

#[test]
fn ros2_converges_at_order_two_for_any_jacobian() {
    assert_order_for_any_jacobian(Scheme::LinearlyImplicit, "ROS2", 2.0);
}

#[test]
fn ros34pw2_converges_at_order_three_for_any_jacobian() {
    assert_order_for_any_jacobian(Scheme::Ros34pw2, "ROS34PW2", 3.0);
}

/// The published tableau's own order conditions (Hairer & Wanner II, IV.7, for W-methods:
/// `J` and `F'` as separate elementary differentials, trees up to order 3), evaluated on
/// the coefficients in their original form; the table of the conditions, not the code
/// that uses the coefficients, is what a misprint would break.
#[test]
fn ros34pw2_satisfies_the_w_order_conditions_to_order_three() {
    let t = schemes::ROS34PW2;
    let s = 4;
    // `alpha_i = sum_j alpha_ij`, `g_i = sum_{j <= i} gamma_ij` (with the diagonal).
    let alpha_i: Vec<f64> = (0..s).map(|i| t.alpha[i].iter().sum()).collect();
    let g_i: Vec<f64> = (0..s).map(|i| t.gamma[i].iter().sum()).collect();
    let b = &t.b;
    let dot = |w: &[f64], v: &[f64]| w.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    let mat =
        |m: &[[f64; 4]; 4], v: &[f64]| -> Vec<f64> { (0..s).map(|i| dot(&m[i], v)).collect() };
    let conditions = [
        ("sum b = 1", b.iter().sum::<f64>(), 1.0),
        ("b.alpha = 1/2", dot(b, &alpha_i), 0.5),
        ("b.g = 0", dot(b, &g_i), 0.0),
        (
            "b.alpha^2 = 1/3",
            dot(b, &alpha_i.iter().map(|a| a * a).collect::<Vec<_>>()),
            1.0 / 3.0,
        ),
        (
            "b.A.alpha = 1/6",
            dot(b, &mat(&t.alpha, &alpha_i)),
            1.0 / 6.0,
        ),
        ("b.A.g = 0", dot(b, &mat(&t.alpha, &g_i)), 0.0),
        ("b.G.alpha = 0", dot(b, &mat(&t.gamma, &alpha_i)), 0.0),
        ("b.G.g = 0", dot(b, &mat(&t.gamma, &g_i)), 0.0),
    ];
    for (name, value, exact) in conditions {
        eprintln!("{name}: {value:.17}");
        assert!(
            (value - exact).abs() < 1e-14,
            "{name}: {value} against {exact}"
        );
    }
    // The embedded solution is of order 2 for any `J`.
    let bh = &t.b_hat;
    for (name, value, exact) in [
        ("sum b^ = 1", bh.iter().sum::<f64>(), 1.0),
        ("b^.alpha = 1/2", dot(bh, &alpha_i), 0.5),
        ("b^.g = 0", dot(bh, &g_i), 0.0),
    ] {
        assert!(
            (value - exact).abs() < 1e-14,
            "{name}: {value} against {exact}"
        );
    }
}

/// `|y|^2`, the rotation's invariant, standing for a volume.
fn rotation_volume(y: &[f64]) -> (f64, Vec<f64>) {
    (y[0] * y[0] + y[1] * y[1], vec![2.0 * y[0], 2.0 * y[1]])
}

/// ROS2's stability function `R(z) = 1 + z a (2 + (z - 2) a / 2)`, `a = 1/(1 - gamma z)`,
/// at a complex `z = (re, im)`, as `(re, im)`.
fn ros2_stability((x, y): (f64, f64)) -> (f64, f64) {
    let g = 1.0 + std::f64::consts::FRAC_1_SQRT_2;
    let mul = |(a, b): (f64, f64), (c, e): (f64, f64)| (a * c - b * e, a * e + b * c);
    // a = 1/(1 - g z) = conj(1 - g z)/|1 - g z|^2.
    let (dr, di) = (1.0 - g * x, -g * y);
    let n = dr * dr + di * di;
    let a = (dr / n, -di / n);
    let inner = mul((x - 2.0, y), a);
    let r = mul(mul((x, y), a), (2.0 + 0.5 * inner.0, 0.5 * inner.1));
    (1.0 + r.0, r.1)
}

/// `|R(i y)|^2`.
fn ros2_gain_squared(y: f64) -> f64 {
    let (re, im) = ros2_stability((0.0, y));
    re * re + im * im
}

#[test]
fn volume_projection_keeps_the_invariant_and_the_order() {
    let ode = Ode {
        volume: Some(rotation_volume),
        ..rotation_ode(rotation_j)
    };
    let li = Scheme::LinearlyImplicit;
    // Unprojected, L-stable ROS2 damps the rotation: |y|^2 falls by |R(i h)|^(2n) - 1
    // over n steps (-1.5e-2 at h = 1/8 over t = 1), the "volume" the scheme loses.
    let h = 0.125;
    let (y, _) = integrate(
        &ode,
        ode.y0.to_vec(),
        0.0,
        1.0,
        &[],
        &fixed(h, li, 1),
        |_| true,
    )
    .expect("the run ends");
    let lost = rotation_volume(&y).0 - 1.0;
    let predicted = ros2_gain_squared(h).powi(8) - 1.0;
    eprintln!("ROS2 rotation, h = 1/8: |y|^2 - 1 = {lost:.6e}, from R(ih): {predicted:.6e}");
    assert!(
        (lost - predicted).abs() < 1e-12,
        "unprojected loss {lost:e} against {predicted:e}"
    );
    // Projected: |y|^2 = 1 to rounding after every step, and still order 2.
    let projected = |h| StepParams {
        volume_projection: true,
        ..fixed(h, li, 1)
    };
    let mut worst = 0.0f64;
    let (_, stats) = integrate(&ode, ode.y0.to_vec(), 0.0, 1.0, &[], &projected(h), |c| {
        worst = worst.max((rotation_volume(c.state).0 - 1.0).abs());
        true
    })
    .expect("the run ends");
    eprintln!(
        "projected: max ||y|^2 - 1| = {worst:.1e}, projections sum {:.6e}, flux {:.1e}",
        stats.volume_projected, stats.volume_flux
    );
    assert!(worst < 1e-14, "projected: |y|^2 off by {worst:e}");
    // Each step starts from |y|^2 = 1 and loses 1 - |R(ih)|^2, which its projection
    // restores; the rates themselves are flux-free.
    let restored = 8.0 * (1.0 - ros2_gain_squared(h));
    assert!(
        (stats.volume_projected - restored).abs() < 1e-13,
        "projections {:e} against the step losses {restored:e}",
        stats.volume_projected
    );
    assert!(
        stats.volume_flux.abs() < 1e-15,
        "flux {:e}",
        stats.volume_flux
    );
    assert_order("ROS2 rotation, projected", orders_of(&ode, projected), 2.0);
    // The explicit scheme refuses it.
    let explicit = StepParams {
        volume_projection: true,
        ..fixed(h, Scheme::Explicit, 1)
    };
    assert!(matches!(
        explicit.validate(),
        Err(SimError::InvalidParameter {
            name: "volume_projection",
            ..
        })
    ));
}

/// The rotation in `(y0, y1)` with `y2` at rest: `V = |y|^2` and `A = y0^2 + y1^2` are both
/// invariants (`V - A = y2^2`), standing for a vesicle's volume and area.
fn rotation_3(y: &[f64]) -> Vec<f64> {
    vec![y[1], -y[0], 0.0]
}
fn rotation_3_j(_: &[f64]) -> Vec<f64> {
    vec![0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
}
fn rotation_3_exact(t: f64) -> Vec<f64> {
    vec![t.cos(), -t.sin(), 0.5]
}
fn rotation_3_volume(y: &[f64]) -> (f64, Vec<f64>) {
    let v = y.iter().map(|x| x * x).sum();
    (v, y.iter().map(|x| 2.0 * x).collect())
}
fn rotation_3_area(y: &[f64]) -> (f64, Vec<f64>) {
    (y[0] * y[0] + y[1] * y[1], vec![2.0 * y[0], 2.0 * y[1], 0.0])
}

#[test]
fn area_projection_keeps_both_invariants_where_the_volume_alone_does_not() {
    let ode = Ode {
        rate: rotation_3,
        jacobian: rotation_3_j,
        y0: &[1.0, 0.0, 0.5],
        exact: rotation_3_exact,
        volume: Some(rotation_3_volume),
        area: Some(rotation_3_area),
    };
    let li = Scheme::LinearlyImplicit;
    let h = 0.125;
    let run = |area_projection: bool| {
        let params = StepParams {
            volume_projection: true,
            area_projection,
            ..fixed(h, li, 1)
        };
        let (mut worst_v, mut worst_a) = (0.0f64, 0.0f64);
        let (_, stats) = integrate(&ode, ode.y0.to_vec(), 0.0, 1.0, &[], &params, |c| {
            worst_v = worst_v.max((rotation_3_volume(c.state).0 - 1.25).abs());
            worst_a = worst_a.max((rotation_3_area(c.state).0 - 1.0).abs());
            true
        })
        .expect("the run ends");
        (worst_v, worst_a, stats)
    };
    // The volume alone: kept, but the step's loss in (y0, y1) is partly restored through y2,
    // and the area is left short.
    let (v_only, a_off, _) = run(false);
    eprintln!("volume projected: |V - V0| <= {v_only:.1e}, |A - A0| up to {a_off:.3e}");
    assert!(v_only < 1e-14, "volume off by {v_only:e}");
    assert!(a_off > 1e-3, "the area should move: {a_off:e}");
    // Both: kept to rounding; each step loses 1 - |R(ih)|^2 of A (and of V), which the
    // projection restores, without touching y2 (V - A = y2^2 holds already).
    let (v_both, a_both, stats) = run(true);
    eprintln!(
        "volume and area projected: |V - V0| <= {v_both:.1e}, |A - A0| <= {a_both:.1e}, sums {:.6e} (V), {:.6e} (A)",
        stats.volume_projected, stats.area_projected
    );
    assert!(v_both < 1e-14 && a_both < 1e-14, "{v_both:e}, {a_both:e}");
    let restored = 8.0 * (1.0 - ros2_gain_squared(h));
    assert!(
        (stats.area_projected - restored).abs() < 1e-13,
        "area projections {:e} against the step losses {restored:e}",
        stats.area_projected
    );
    assert!(
        (stats.volume_projected - restored / 1.25).abs() < 1e-13,
        "volume projections {:e} against {:e}",
        stats.volume_projected,
        restored / 1.25
    );
    // Still of order 2.
    let projected = |h| StepParams {
        volume_projection: true,
        area_projection: true,
        ..fixed(h, li, 1)
    };
    assert_order(
        "ROS2 rotation, volume and area projected",
        orders_of(&ode, projected),
        2.0,
    );
    // Without the volume projection it is refused.
    let alone = StepParams {
        area_projection: true,
        ..fixed(h, li, 1)
    };
    assert!(matches!(
        alone.validate(),
        Err(SimError::InvalidParameter {
            name: "area_projection",
            ..
        })
    ));
}

/// `y' = a y`, `a = GROWTH`: a "volume" `V = y` with the flux `dV/dt = a y`.
const GROWTH: f64 = 0.01;
fn growth(y: &[f64]) -> Vec<f64> {
    vec![GROWTH * y[0]]
}
fn growth_j(_: &[f64]) -> Vec<f64> {
    vec![GROWTH]
}
fn growth_exact(t: f64) -> Vec<f64> {
    vec![(GROWTH * t).exp()]
}
fn growth_volume(y: &[f64]) -> (f64, Vec<f64>) {
    (y[0], vec![1.0])
}

#[test]
fn projected_runs_integrate_the_flux_and_stop_on_it() {
    let ode = Ode {
        rate: growth,
        jacobian: growth_j,
        y0: &[1.0],
        exact: growth_exact,
        volume: Some(growth_volume),
        area: None,
    };
    let params = StepParams {
        volume_projection: true,
        ..fixed(0.125, Scheme::LinearlyImplicit, 1)
    };
    // Projected, `y` stays 1, so the flux is `a` at every step and its integral `a t`.
    let (y, stats) = integrate(&ode, vec![1.0], 0.0, 2.0, &[], &params, |_| true).unwrap();
    assert!((y[0] - 1.0).abs() < 1e-15, "y = {}", y[0]);
    assert!(
        (stats.volume_flux - 2.0 * GROWTH).abs() < 1e-15,
        "flux integral {:e}, exact {:e}",
        stats.volume_flux,
        2.0 * GROWTH
    );
    // Each step grows `y` from 1 to `R(a h)` (ROS2's stability function at a real `z`),
    // which the projection takes back.
    let r = ros2_stability((GROWTH * 0.125, 0.0)).0;
    assert!(
        (stats.volume_projected + 16.0 * (r - 1.0)).abs() < 1e-15,
        "projections {:e}, exact {:e}",
        stats.volume_projected,
        -16.0 * (r - 1.0)
    );
    // The volume limit applies to the flux integral: a t = 0.02 passes 0.015 at t = 1.5.
    let err = integrate(
        &ode,
        vec![1.0],
        0.0,
        2.0,
        &[],
        &StepParams {
            max_volume_drift: 0.015,
            ..params
        },
        |_| true,
    )
    .unwrap_err();
    match err {
        SimError::Diverged { time, quantity, .. } => {
            assert!(quantity.starts_with("volume flux"), "{quantity}");
            assert!((time - 1.625).abs() < 1e-12, "stopped at t = {time}");
        }
        e => panic!("expected a volume-flux stop, got {e}"),
    }
}

/// The error ratio of one step of size `h` from `y0` at tolerance 1 (the estimate itself).
fn one_step_estimate(ode: &Ode, scheme: Scheme, h: f64) -> f64 {
    let y0 = ode.y0;
    let mut stats = StepStats::default();
    let ctx = StepContext {
        h,
        tolerance: 1.0,
        t: 0.0,
        step: 1,
        volume_target: None,
        area_target: None,
    };
    let y0v = y0.to_vec();
    let mut ev = ode.evaluate(&y0v, None, false).unwrap();
    let attempt = match Stepper::<DenseJ>::new(scheme, 1) {
        Stepper::Explicit => schemes::bs32_attempt(ode, y0, &ev, ctx, &mut stats),
        Stepper::Implicit(mut r) => r.attempt(ode, (y0, &y0v, &mut ev), ctx, &mut stats),
    };
    match attempt.unwrap() {
        Attempt::Done { ratio, .. } | Attempt::Rejected { ratio } => ratio,
        _ => panic!("a step of the riccati equation cannot fail"),
    }
}

#[test]
fn the_error_estimates_scale_as_the_controller_assumes() {
    let ric = riccati_ode();
    for scheme in [Scheme::Explicit, Scheme::LinearlyImplicit, Scheme::Ros34pw2] {
        let stepper = Stepper::<DenseJ>::new(scheme, 1);
        let e: Vec<f64> = (4..=8)
            .map(|k| one_step_estimate(&ric, scheme, 0.5f64.powi(k)))
            .collect();
        let powers: Vec<f64> = e.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
        eprintln!("{scheme:?}: estimates {e:?}, powers {powers:.3?}");
        let last = *powers.last().unwrap();
        assert!(
            (last - stepper.error_power()).abs() < 0.1,
            "{scheme:?}: the estimate scales as h^{last:.3}, the controller assumes h^{}",
            stepper.error_power()
        );
    }
}

/// An adaptive run of the stiff problem over `[0, 1]` at tolerance `tol`: the error at the
/// end and the steps taken (accepted, rejected).
fn stiff_run(scheme: Scheme, tol: f64, jacobian_every: usize) -> (f64, usize, usize) {
    let ode = Ode {
        rate: stiff,
        jacobian: stiff_j,
        y0: &[1.0, 0.0],
        exact: stiff_exact,
        volume: None,
        area: None,
    };
    let params = StepParams {
        tolerance: tol,
        initial_step: 1e-6,
        max_step: 1.0,
        min_step: 1e-12,
        scheme,
        jacobian_every,
        ..StepParams::default()
    };
    let (y, stats) =
        integrate(&ode, vec![1.0, 0.0], 0.0, 1.0, &[], &params, |_| true).expect("the run ends");
    (
        max_diff(&y, &stiff_exact(1.0)),
        stats.accepted,
        stats.rejected,
    )
}

#[test]
fn ros2_steps_a_stiff_problem_by_accuracy_the_explicit_scheme_by_stability() {
    // BS3's real stability interval is about [-2.51, 0]: on `u' = -k u` its steps are
    // bound by h < 2.51/k, i.e. at least 1/(2.51e-4) ~ 4000 steps over [0, 1].
    let (e_ex, acc_ex, rej_ex) = stiff_run(Scheme::Explicit, 1e-6, 1);
    let (e_li, acc_li, rej_li) = stiff_run(Scheme::LinearlyImplicit, 1e-6, 1);
    eprintln!("k = {STIFF_K:e}, tolerance 1e-6: explicit {acc_ex} + {rej_ex} rejected steps, error {e_ex:.2e}; ROS2 (J every step) {acc_li} + {rej_li}, error {e_li:.2e}");
    assert!(
        acc_ex >= 3500,
        "explicit: {acc_ex} steps, below its stability bound"
    );
    assert!(
        acc_li * 5 < acc_ex,
        "ROS2: {acc_li} steps, not bound by accuracy"
    );
    assert!(
        rej_li <= 2 + acc_li / 100,
        "ROS2: {rej_li} rejected of {acc_li}"
    );
    for (name, e) in [("explicit", e_ex), ("ROS2", e_li)] {
        assert!(e < 1e-5, "{name}: error {e:.2e} at tolerance 1e-6");
    }
    // Measured, printed, not asserted: a `J` kept over several steps costs a rejection per
    // refresh here. Its coupling entry `-k sin s` is off by `~k h` after one step and the
    // W-method's error constant carries `F' - J`, so the step after a refresh is rejected,
    // and the rejection refreshes `J` (docs/design.md, "Refresh of J").
    for every in [2, 4, 8] {
        let (e, a, r) = stiff_run(Scheme::LinearlyImplicit, 1e-6, every);
        eprintln!("ROS2, J every {every} accepted steps: {a} + {r} rejected, error {e:.2e}");
    }
    // With the step set by accuracy, ROS2's error falls with its tolerance and its step
    // count grows about as tolerance^(-1/2) (the estimate is O(h^2)).
    let (e_li2, acc_li2, _) = stiff_run(Scheme::LinearlyImplicit, 1e-8, 1);
    eprintln!("ROS2 at tolerance 1e-8: {acc_li2} steps, error {e_li2:.2e}");
    assert!(
        e_li2 < 0.1 * e_li,
        "ROS2: error {e_li2:.2e} at 1e-8 against {e_li:.2e} at 1e-6"
    );
    let growth = acc_li2 as f64 / acc_li as f64;
    assert!(
        (5.0..20.0).contains(&growth),
        "ROS2: steps x{growth:.2} for a tolerance 100 times smaller, expected about 10"
    );
}

#[test]
fn ros34pw2_steps_a_stiff_problem_by_accuracy_at_order_three() {
    let (e_ex, acc_ex, _) = stiff_run(Scheme::Explicit, 1e-6, 1);
    let (e2, acc2, rej2) = stiff_run(Scheme::LinearlyImplicit, 1e-6, 1);
    let mut runs = Vec::new();
    for tol in [1e-6, 1e-8] {
        let (e, a, r) = stiff_run(Scheme::Ros34pw2, tol, 1);
        eprintln!("ROS34PW2 at tolerance {tol:e}: {a} + {r} rejected, error {e:.2e}");
        assert!(
            e < 10.0 * tol,
            "ROS34PW2: error {e:.2e} at tolerance {tol:e}"
        );
        // Printed, not asserted: the few rejections fall in the initial transient, where the
        // step grows fourfold per step from 1e-6 (2 of 20 at 1e-6, 3 of 61 at 1e-8).
        runs.push(a);
    }
    eprintln!(
        "tolerance 1e-6: explicit {acc_ex} steps (error {e_ex:.2e}), ROS2 {acc2} + {rej2} \
         (error {e2:.2e}), ROS34PW2 {}",
        runs[0]
    );
    assert!(
        runs[0] * 5 < acc_ex,
        "ROS34PW2: {} steps, not bound by accuracy",
        runs[0]
    );
    // Its estimate is O(h^3): the steps grow about as tolerance^(-1/3), 100^(1/3) = 4.6.
    let growth = runs[1] as f64 / runs[0] as f64;
    assert!(
        (2.5..8.0).contains(&growth),
        "ROS34PW2: steps x{growth:.2} for a tolerance 100 times smaller, expected about 4.6"
    );
}

#[test]
fn an_interrupted_explicit_run_continues_bit_for_bit() {
    let ode = riccati_ode();
    let params = StepParams {
        tolerance: 1e-8,
        ..StepParams::default()
    };
    let outputs = [0.5, 1.0, 1.5];
    let (whole, whole_stats) =
        integrate(&ode, vec![1.0], 0.0, 2.0, &outputs, &params, |_| true).unwrap();
    let mut at = None;
    let (half, _) = integrate(&ode, vec![1.0], 0.0, 2.0, &outputs, &params, |c| {
        if c.time == 1.0 {
            at = Some((
                c.time,
                Resume {
                    next_step: c.next_step,
                    stats: *c.stats,
                    area0: f64::NAN,
                    volume0: f64::NAN,
                },
            ));
            return false;
        }
        true
    })
    .unwrap();
    let (t1, resume) = at.expect("the run passes t = 1");
    let (rest, rest_stats) =
        integrate_resumed(&ode, half, t1, 2.0, &outputs, &params, Some(resume), |_| {
            true
        })
        .unwrap();
    assert_eq!(rest, whole, "continued and uninterrupted runs differ");
    assert_eq!(rest_stats.accepted, whole_stats.accepted);
    assert!(max_diff(&whole, &riccati_exact(2.0)) < 1e-7);
}
