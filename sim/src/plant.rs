//! Simulated geared joint drives of the CRS A465: the "robot" of the
//! simulation (thesis 6.9.1: six independently controlled, highly geared,
//! non-backdrivable joints, each under a 1 kHz PID loop).
//!
//! Per joint, on the joint side of the gearbox:
//!
//! ```text
//! J qdd = tau - b qd - tau_c tanh(qd / QD_SMOOTH)
//! tau   = sat( J qdd_ref + b qd_ref + kp e + ki int(e) + kd (qd_ref - qd) ),  e = q_ref - q
//! ```
//!
//! J is the constant joint-side inertia (motor rotor times the gear ratio
//! squared dominates in a highly geared arm, so configuration-dependent link
//! inertia and gravity are left out; a non-backdrivable gear takes the
//! gravity load). The torque is computed once per call, as the 1 kHz digital
//! controller does, and held over the call (zero-order hold) while the
//! mechanics are integrated in sub-steps.

/// Number of joints.
pub const JOINTS: usize = 6;

/// Velocity scale of the smoothed Coulomb friction, rad/s: `tanh(qd / 1e-3)`
/// reaches 76 % of the full friction at 1 mrad/s. A discontinuous sign
/// would chatter in the integration; this keeps it smooth.
pub const QD_SMOOTH_RAD_S: f64 = 1e-3;

/// Largest integration sub-step, s: 10 sub-steps per 1 ms call.
pub const MAX_SUBSTEP_S: f64 = 1e-4;

/// Most sub-steps per call (a call after a long stall integrates at a
/// coarser step rather than without bound).
const MAX_SUBSTEPS: usize = 1000;

/// Mechanical parameters of one joint drive (joint side of the gear).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParams {
    /// Inertia J, motor plus reflected load, kg m^2.
    pub inertia_kgm2: f64,
    /// Viscous friction b, N m s/rad.
    pub viscous_nms_per_rad: f64,
    /// Coulomb friction tau_c, N m.
    pub coulomb_nm: f64,
    /// Actuator torque saturation |tau| <= tau_max, N m.
    pub torque_limit_nm: f64,
}

impl DriveParams {
    /// Tuning defaults for the CRS A465 (the scenario's `[truth]` overrides
    /// them). Plausible for a ~100:1 geared arm: a few 1e-5 kg m^2 of rotor
    /// inertia reflected through the gear gives 0.03-0.5 kg m^2, largest at
    /// the base; friction is a few percent of the torque limit; the limits
    /// allow about 100 rad/s^2 on every joint, well above the interpolator's
    /// acceleration limits, so saturation only happens on faults.
    pub fn crs_a465_default() -> [DriveParams; JOINTS] {
        let j = [0.45, 0.50, 0.20, 0.05, 0.05, 0.03];
        let b = [1.5, 1.5, 0.8, 0.2, 0.2, 0.1];
        let c = [2.0, 2.0, 1.0, 0.3, 0.3, 0.2];
        let t = [60.0, 60.0, 30.0, 8.0, 8.0, 5.0];
        std::array::from_fn(|i| DriveParams {
            inertia_kgm2: j[i],
            viscous_nms_per_rad: b[i],
            coulomb_nm: c[i],
            torque_limit_nm: t[i],
        })
    }
}

/// PID gains of one joint: `kp` N m/rad, `ki` N m/(rad s), `kd` N m s/rad.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
}

/// Pole frequency of the default gains, Hz: a critically damped triple pole
/// at 25 Hz (the brief asks for 20-30 Hz), 40 times below the 1 kHz loop,
/// so the zero-order hold costs under 5 degrees of phase there.
pub const DEFAULT_POLE_HZ: f64 = 25.0;

impl PidGains {
    /// Gains placing the tracking-error dynamics, with exact feed-forward,
    /// `J s^3 + (b + kd) s^2 + kp s + ki`, at a triple real pole
    /// `(s + w)^3`, `w = 2 pi pole_hz`: critically damped, no overshoot from
    /// a disturbance. `kp = 3 J w^2`, `ki = J w^3`, `kd = 3 J w - b`
    /// (at least 0 when the viscous friction alone already damps more).
    pub fn critically_damped(drive: &DriveParams, pole_hz: f64) -> Self {
        let w = 2.0 * std::f64::consts::PI * pole_hz;
        let j = drive.inertia_kgm2;
        Self {
            kp: 3.0 * j * w * w,
            ki: j * w * w * w,
            kd: (3.0 * j * w - drive.viscous_nms_per_rad).max(0.0),
        }
    }

    /// [`PidGains::critically_damped`] at [`DEFAULT_POLE_HZ`] for
    /// [`DriveParams::crs_a465_default`].
    pub fn crs_a465_default() -> [PidGains; JOINTS] {
        DriveParams::crs_a465_default().map(|d| Self::critically_damped(&d, DEFAULT_POLE_HZ))
    }
}

/// Six simulated joint drives under PID control.
#[derive(Debug, Clone)]
pub struct Plant {
    params: [DriveParams; JOINTS],
    gains: [PidGains; JOINTS],
    q: [f64; JOINTS],
    qd: [f64; JOINTS],
    /// Integral of the position error, rad s.
    integral: [f64; JOINTS],
    torque: [f64; JOINTS],
    saturated: [bool; JOINTS],
    invalid_references: u64,
}

impl Plant {
    /// Drives at rest at `q0_rad`.
    pub fn new(
        q0_rad: [f64; JOINTS],
        params: [DriveParams; JOINTS],
        gains: [PidGains; JOINTS],
    ) -> Self {
        Self {
            params,
            gains,
            q: q0_rad,
            qd: [0.0; JOINTS],
            integral: [0.0; JOINTS],
            torque: [0.0; JOINTS],
            saturated: [false; JOINTS],
            invalid_references: 0,
        }
    }

    /// One control period of `dt_s`: computes the PID torque from the
    /// reference (rad, rad/s, rad/s^2) and the current measurement, holds it
    /// and integrates the mechanics. A `dt_s` that is not finite and positive
    /// does nothing. A joint whose reference is not finite gets zero torque
    /// for this period (its amplifier is disabled, as a real drive faults)
    /// and is counted in [`Plant::invalid_references`].
    pub fn step(
        &mut self,
        q_ref_rad: &[f64; JOINTS],
        qd_ref_rad_s: &[f64; JOINTS],
        qdd_ref_rad_s2: &[f64; JOINTS],
        dt_s: f64,
    ) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        for j in 0..JOINTS {
            let r = (q_ref_rad[j], qd_ref_rad_s[j], qdd_ref_rad_s2[j]);
            if r.0.is_finite() && r.1.is_finite() && r.2.is_finite() {
                self.control(j, r, dt_s);
            } else {
                self.torque[j] = 0.0;
                self.saturated[j] = false;
                self.invalid_references += 1;
            }
        }
        let n = ((dt_s / MAX_SUBSTEP_S).ceil() as usize).clamp(1, MAX_SUBSTEPS);
        let h = dt_s / n as f64;
        for j in 0..JOINTS {
            for _ in 0..n {
                self.integrate(j, h);
            }
        }
    }

    /// PID with reference feed-forward and conditional-integration
    /// anti-windup: the error is not integrated while the actuator saturates
    /// unless it drives the torque back out of saturation, so the integrator
    /// cannot wind up during a long saturated move and cause an overshoot.
    fn control(&mut self, j: usize, (q_ref, qd_ref, qdd_ref): (f64, f64, f64), dt_s: f64) {
        let (p, g) = (&self.params[j], &self.gains[j]);
        let e = q_ref - self.q[j];
        let raw = p.inertia_kgm2 * qdd_ref
            + p.viscous_nms_per_rad * qd_ref
            + g.kp * e
            + g.ki * self.integral[j]
            + g.kd * (qd_ref - self.qd[j]);
        let limit = p.torque_limit_nm;
        let tau = raw.clamp(-limit, limit);
        let saturated = raw.abs() > limit;
        if !saturated || (e > 0.0) != (raw > 0.0) {
            self.integral[j] += e * dt_s;
        }
        self.torque[j] = tau;
        self.saturated[j] = saturated;
    }

    /// One sub-step of semi-implicit Euler: the velocity update treats the
    /// friction (viscous and the steep smoothed Coulomb term, whose slope
    /// tau_c / QD_SMOOTH is up to 2000 N m s/rad) linearly implicitly, which
    /// is stable for any step; the position then advances with the new
    /// velocity (symplectic Euler).
    fn integrate(&mut self, j: usize, h: f64) {
        let p = &self.params[j];
        let v = self.qd[j];
        let x = v / QD_SMOOTH_RAD_S;
        let th = x.tanh();
        let friction = p.viscous_nms_per_rad * v + p.coulomb_nm * th;
        let dfriction = p.viscous_nms_per_rad + p.coulomb_nm * (1.0 - th * th) / QD_SMOOTH_RAD_S;
        let accel = (self.torque[j] - friction) / p.inertia_kgm2;
        let v_new = v + h * accel / (1.0 + h * dfriction / p.inertia_kgm2);
        self.qd[j] = v_new;
        self.q[j] += h * v_new;
    }

    /// Measured joint positions (rad) and velocities (rad/s).
    pub fn measured(&self) -> ([f64; JOINTS], [f64; JOINTS]) {
        (self.q, self.qd)
    }

    /// Torque applied over the last period, N m.
    pub fn torque(&self) -> [f64; JOINTS] {
        self.torque
    }

    /// Whether each actuator saturated in the last period.
    pub fn saturated(&self) -> [bool; JOINTS] {
        self.saturated
    }

    /// Integral of the position error, rad s (the integrator state).
    pub fn error_integral(&self) -> [f64; JOINTS] {
        self.integral
    }

    /// Joint periods run with a non-finite reference since start.
    pub fn invalid_references(&self) -> u64 {
        self.invalid_references
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    fn plant(q0: [f64; JOINTS]) -> Plant {
        Plant::new(
            q0,
            DriveParams::crs_a465_default(),
            PidGains::crs_a465_default(),
        )
    }

    /// Rest-to-rest quintic over `h` in `t` at time `s` (rad, rad/s, rad/s^2).
    fn quintic(h: f64, t: f64, time: f64) -> (f64, f64, f64) {
        let s = (time / t).clamp(0.0, 1.0);
        let q = h * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
        let qd = h / t * 30.0 * s * s * (1.0 - s) * (1.0 - s);
        let qdd = h / (t * t) * 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s);
        (q, qd, qdd)
    }

    /// Tracks out-and-back quintics of `h` rad in `t` s on every joint (so
    /// each joint reverses, the hardest case for the uncompensated Coulomb
    /// friction), then holds; returns the largest tracking error while
    /// moving and the error at the end of a 1 s hold.
    fn track(h: f64, t: f64) -> (f64, f64) {
        let q0 = [0.1, 1.5, -1.5, 0.2, -0.3, 0.4];
        let mut p = plant(q0);
        let (mut max_moving, mut k) = (0.0f64, 0u32);
        let total = 2.0 * t + 1.0;
        let mut e_end = 0.0;
        while f64::from(k) * DT <= total {
            let time = f64::from(k) * DT;
            let (a, b) = (quintic(h, t, time), quintic(-h, t, time - t));
            let r = (a.0 + b.0, a.1 + b.1, a.2 + b.2);
            let q_ref = q0.map(|q| q + r.0);
            let (q, _) = p.measured();
            let e = (0..JOINTS)
                .map(|j| (q_ref[j] - q[j]).abs())
                .fold(0.0, f64::max);
            if time <= 2.0 * t {
                max_moving = max_moving.max(e);
            }
            e_end = e;
            p.step(&q_ref, &[r.1; JOINTS], &[r.2; JOINTS], DT);
            k += 1;
        }
        (max_moving, e_end)
    }

    #[test]
    fn tracks_a_full_speed_quintic_within_half_a_milliradian() {
        // h = 1.2 rad in 0.75 s: peak 3.0 rad/s, 12.3 rad/s^2.
        let (moving, end) = track(1.2, 0.75);
        assert!(moving < 5e-4, "tracking error {moving} rad");
        assert!(end < 1e-4, "settled error {end} rad");
    }

    #[test]
    fn tracks_the_five_percent_scale_within_a_fifth_of_a_milliradian() {
        // 5 % of full speed: peak 0.15 rad/s. The error is mostly the
        // uncompensated Coulomb friction at the reversal (~tau_c / kp), so it
        // hardly shrinks with the speed.
        let (moving, end) = track(0.06, 0.75);
        assert!(moving < 2e-4, "tracking error {moving} rad");
        assert!(end < 1e-4, "settled error {end} rad");
    }

    #[test]
    fn gains_place_a_critically_damped_triple_pole() {
        let d = DriveParams::crs_a465_default()[1];
        let g = PidGains::critically_damped(&d, 25.0);
        let w = 2.0 * std::f64::consts::PI * 25.0;
        let j = d.inertia_kgm2;
        // J s^3 + (b + kd) s^2 + kp s + ki == J (s + w)^3
        assert!((d.viscous_nms_per_rad + g.kd - 3.0 * j * w).abs() < 1e-9);
        assert!((g.kp - 3.0 * j * w * w).abs() < 1e-6);
        assert!((g.ki - j * w * w * w).abs() < 1e-3);
    }

    /// Response to a 0.5 rad step with no feed-forward, which asks for
    /// ~1e4 N m and saturates every actuator: (peak overshoot / step per
    /// joint, periods joint 1 saturated, final state).
    fn saturated_step(gains: [PidGains; JOINTS]) -> ([f64; JOINTS], usize, Plant) {
        let mut p = Plant::new([0.0; JOINTS], DriveParams::crs_a465_default(), gains);
        let step = 0.5;
        let limits = DriveParams::crs_a465_default().map(|d| d.torque_limit_nm);
        let mut peak = [0.0f64; JOINTS];
        let mut saturated_periods = 0;
        for _ in 0..3000 {
            p.step(&[step; JOINTS], &[0.0; JOINTS], &[0.0; JOINTS], DT);
            let (q, _) = p.measured();
            for j in 0..JOINTS {
                assert!(p.torque()[j].abs() <= limits[j]);
                peak[j] = peak[j].max(q[j]);
            }
            saturated_periods += usize::from(p.saturated()[0]);
        }
        (peak.map(|x| (x - step) / step), saturated_periods, p)
    }

    #[test]
    fn saturated_step_recovers_without_windup_overshoot() {
        // A saturated PD overshoots by itself (it brakes too late at the
        // torque limit); the integrator must add nothing to that, which a
        // wound-up integral (0.5 rad x 0.1 s x ki ~ 1e4 N m) would.
        let pd_only = PidGains::crs_a465_default().map(|g| PidGains { ki: 0.0, ..g });
        let (pd_overshoot, _, _) = saturated_step(pd_only);
        let (overshoot, saturated_periods, p) = saturated_step(PidGains::crs_a465_default());
        assert!(saturated_periods > 20, "{saturated_periods}");
        let (q, qd) = p.measured();
        for j in 0..JOINTS {
            assert!(
                overshoot[j] < pd_overshoot[j] + 0.02,
                "joint {j}: overshoot {} vs PD {}",
                overshoot[j],
                pd_overshoot[j]
            );
            assert!(
                (q[j] - 0.5).abs() < 1e-4 && qd[j].abs() < 1e-3,
                "joint {j} not settled"
            );
        }
    }

    #[test]
    fn bad_inputs_do_not_corrupt_the_state() {
        let mut p = plant([0.0; JOINTS]);
        p.step(&[0.1; JOINTS], &[0.0; JOINTS], &[0.0; JOINTS], f64::NAN);
        p.step(&[0.1; JOINTS], &[0.0; JOINTS], &[0.0; JOINTS], -1e-3);
        assert_eq!(p.measured(), ([0.0; JOINTS], [0.0; JOINTS]));
        let mut q_ref = [0.0; JOINTS];
        q_ref[2] = f64::NAN;
        q_ref[0] = 0.01;
        p.step(&q_ref, &[0.0; JOINTS], &[0.0; JOINTS], DT);
        assert_eq!(p.torque()[2], 0.0);
        assert!(p.torque()[0] > 0.0);
        assert_eq!(p.invalid_references(), 1);
        let (q, qd) = p.measured();
        assert!(q.iter().chain(&qd).all(|x| x.is_finite()));
    }
}
