//! The vibrator as a machine: its stroke, flow, force and power envelope,
//! applied every solver step on the real motion of the top node.
//!
//! Without an envelope ([`super::ModelSpec::vibrator`] is `None`) the
//! vibrator is an ideal force source and this module is not used.
//!
//! # What is delivered
//!
//! The actuator is asked for the oscillating force `F_cmd = A sin(phase)` on
//! top of the static hook load. It delivers the force nearest to `F_cmd`
//! that keeps, over the step,
//!
//! 1. the piston within its stroke, `|x_osc| <= X_max`, and its speed within
//!    the flow limit, `|v_osc| <= v_max` (kinematic limits);
//! 2. `|F| <= F_max` and the hydraulic power `|F v_osc| <= P_max` (force
//!    limits; these win over the kinematic ones, since no controller can
//!    make an actuator push harder than its pressure and pumps allow).
//!
//! # Stroke and speed: the actuator's own controller, not end stops
//!
//! The stroke and flow limits are enforced as the actuator's displacement
//! controller cutting force: a force that would carry the piston faster
//! than its flow allows is reduced to the force that puts it exactly at
//! the speed limit at the end of the step, and near a stop the piston's
//! speed toward it is held to (distance left) / [`STROKE_APPROACH_S`], so
//! it decelerates onto the stroke limit and is held there (or pushed
//! back). That force follows from the top node's
//! explicit update, `v' = a - cb F` with `a` everything but the vibrator's
//! force, so the limit is exact for the scheme. Hitting end stops is what a
//! vibrator's controller exists to prevent (it damages the actuator and puts
//! an impact into the string), and an end-stop model would need a stop
//! stiffness and restitution nobody publishes; the cut-force controller
//! needs one parameter beyond the limits, the approach time (10 ms, a
//! position loop of about 16 Hz bandwidth, well above the 0.5-2 Hz where
//! the stroke binds). When the force or power limit
//! leaves too little force to hold the limit, the stroke or speed is
//! exceeded for that step and counted as an overrun.
//!
//! # The oscillating part of the motion
//!
//! Stroke and piston speed are those of the actuator relative to its
//! mount, the travelling block, whose slow motion (the string sliding down
//! at ROP, the string stretching as the WOB changes) the drawworks takes.
//! The mount is modelled as a critically damped second-order tracker of the
//! top displacement with corner [`MOUNT_TRACKING_HZ`]: a type-2 loop, so it
//! follows a constant ROP with no lag (a first-order low-pass would lag by
//! `ROP tau`, about 16 mm at 30 m/h and a 2 s time constant, a fifth of the
//! stroke), while an oscillation at 0.5 Hz (the plant's lowest frequency)
//! passes to the piston at 99% of its amplitude. The alternative, the
//! displacement the string would have without excitation, needs a second
//! model and is not the mean either (vibration changes the WOB, hence the
//! stretch). `x_osc = u_top - x_mount`, `v_osc = v_top - v_mount`.
//!
//! The power is the actuator's work over the step divided by the step: in
//! the leapfrog scheme the top moves `tau v'`, so it is `F v'_osc` exactly.

/// Corner frequency of the mount's tracking of the top's slow motion, Hz
/// (critically damped, type 2). A fifth of the plant's lowest vibrator
/// frequency (0.5 Hz), which still reaches the piston at 96% of its
/// amplitude (the error response `s^2 / (s + w)^2` at 5 w), while the
/// string's sinking when vibration starts (it slides down as the friction
/// lets go, over a few seconds) is followed twice as fast as at 0.05 Hz.
pub const MOUNT_TRACKING_HZ: f64 = 0.1;

/// Time constant of the actuator's approach to its stroke limit, s: the
/// piston may move toward a stop at most (distance left) / this, so it
/// slows down over the last few millimetres instead of stopping within
/// one solver step (which would be a rigid end stop: a velocity jump of
/// up to the flow limit in 0.5 ms, an impact of about 100 g at the top).
/// A sinusoid of amplitude X meets the bound when
/// `X sqrt(1 + (omega T)^2)` reaches the stroke: 99.8% of the stroke is
/// usable at 1 Hz, 95.5% at 5 Hz (the stroke binds only at low frequency:
/// at 10 Hz 60 kN needs 7 mm of a 75 mm stroke).
pub const STROKE_APPROACH_S: f64 = 0.01;

/// The envelope, SI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VibratorSpec {
    /// Half-stroke about the mean position, m.
    pub stroke: f64,
    /// Peak piston speed, m/s.
    pub max_speed: f64,
    /// Largest dynamic force about the static hook load, N.
    pub max_force: f64,
    /// Largest hydraulic power, W.
    pub max_power: f64,
}

/// Which limits bound in a step (bit flags).
pub mod binding {
    pub const STROKE: u8 = 1;
    pub const SPEED: u8 = 2;
    pub const FORCE: u8 = 4;
    pub const POWER: u8 = 8;
    /// The force or power limit left too little force to hold the stroke or
    /// speed limit: the piston went past it this step.
    pub const OVERRUN: u8 = 16;
}

/// Time each limit bound and the peaks reached, since the model was built.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VibratorSaturation {
    /// Time the stroke limit cut the force, s.
    pub stroke_s: f64,
    /// Time the piston speed (flow) limit cut the force, s.
    pub speed_s: f64,
    /// Time the force limit cut the force, s.
    pub force_s: f64,
    /// Time the power limit cut the force, s.
    pub power_s: f64,
    /// Time any limit cut the force, s.
    pub any_s: f64,
    /// Time the stroke or speed was exceeded because force or power could
    /// not hold it, s.
    pub overrun_s: f64,
    /// Largest |x_osc|, m.
    pub peak_stroke: f64,
    /// Largest |v_osc|, m/s.
    pub peak_speed: f64,
    /// Largest |F| delivered, N.
    pub peak_force: f64,
    /// Largest |F v_osc|, W.
    pub peak_power: f64,
}

impl VibratorSaturation {
    /// The limit that cut the force longest (`"stroke"`, `"speed"`,
    /// `"force"` or `"power"`), if any did.
    pub fn longest_binding(&self) -> Option<&'static str> {
        [
            ("stroke", self.stroke_s),
            ("speed", self.speed_s),
            ("force", self.force_s),
            ("power", self.power_s),
        ]
        .into_iter()
        .filter(|&(_, s)| s > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(name, _)| name)
    }

    /// The share of `time` (s) any limit cut the force (0 for no time).
    pub fn any_fraction(&self, time: f64) -> f64 {
        self.any_s / time.max(f64::MIN_POSITIVE)
    }

    /// `"stroke 28%"`: the longest-binding limit and the share of `time`
    /// (s) any limit cut the force; `"-"` if none did.
    pub fn describe(&self, time: f64) -> String {
        match self.longest_binding() {
            Some(name) => format!("{name} {:.1}%", 100.0 * self.any_fraction(time)),
            None => "-".to_string(),
        }
    }
}

/// The actuator now (after the last step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VibratorState {
    /// Piston position relative to its mean, m (downhole positive).
    pub stroke_used: f64,
    /// Piston speed relative to its mount, m/s.
    pub piston_speed: f64,
    /// Force delivered, N (upward positive, like the hook load).
    pub force: f64,
    /// Hydraulic power |F v_osc|, W.
    pub power: f64,
    /// [`binding`] flags of the last step; nonzero = saturating.
    pub binding: u8,
}

impl VibratorState {
    /// Whether any limit cut the force in the last step.
    pub fn saturating(&self) -> bool {
        self.binding != 0
    }
}

/// The envelope with its mount tracker and counters.
#[derive(Debug, Clone, Copy)]
pub struct Envelope {
    spec: VibratorSpec,
    /// Mount position (after the current step's advance), m.
    mount: f64,
    /// Tracker's velocity state, m/s.
    mount_rate: f64,
    /// Mount velocity over the current step, m/s.
    mount_velocity: f64,
    omega: f64,
    state: VibratorState,
    saturation: VibratorSaturation,
    /// [`binding`] flags of every step since [`Envelope::take_window`].
    window_binding: u8,
    /// Largest |x_osc| since [`Envelope::take_window`], m.
    window_peak_stroke: f64,
}

/// What the envelope did over a window of steps (a plant tick).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VibratorWindow {
    /// [`binding`] flags of any step in the window.
    pub binding: u8,
    /// Largest |x_osc| in the window, m.
    pub peak_stroke: f64,
}

impl Envelope {
    /// An envelope whose mount starts at the top's rest position `top`.
    pub fn new(spec: VibratorSpec, top: f64) -> Envelope {
        Envelope {
            spec,
            mount: top,
            mount_rate: 0.0,
            mount_velocity: 0.0,
            omega: std::f64::consts::TAU * MOUNT_TRACKING_HZ,
            state: VibratorState::default(),
            saturation: VibratorSaturation::default(),
            window_binding: 0,
            window_peak_stroke: 0.0,
        }
    }

    /// What happened since the last call (or since the start), and starts
    /// a new window.
    pub fn take_window(&mut self) -> VibratorWindow {
        let w = VibratorWindow {
            binding: self.window_binding,
            peak_stroke: self.window_peak_stroke,
        };
        self.window_binding = 0;
        self.window_peak_stroke = 0.0;
        w
    }

    pub fn spec(&self) -> VibratorSpec {
        self.spec
    }
    pub fn state(&self) -> VibratorState {
        self.state
    }
    pub fn saturation(&self) -> VibratorSaturation {
        self.saturation
    }
    /// Starts the saturation counters and peaks afresh (offline runs count
    /// them over the statistics period only).
    pub fn reset_saturation(&mut self) {
        self.saturation = VibratorSaturation::default();
    }
    /// The mount's position now, m.
    pub fn mount(&self) -> f64 {
        self.mount
    }

    /// The force delivered this step for the command `f_cmd` (N, upward),
    /// given the top's displacement `u` and its explicit update
    /// `v' = a - cb F`. Moves the mount on by one step first.
    #[inline]
    pub fn limit(&mut self, f_cmd: f64, u: f64, a: f64, cb: f64, tau: f64) -> f64 {
        // Mount: critically damped type-2 tracker of u.
        let e = u - self.mount;
        self.mount_rate += tau * self.omega * self.omega * e;
        let step = tau * (self.mount_rate + 2.0 * self.omega * e);
        self.mount += step;
        self.mount_velocity = step / tau;
        let vm = self.mount_velocity;
        let s = self.spec;

        // Kinematic interval of v': speed, then stroke clipped into it.
        let (speed_lo, speed_hi) = (vm - s.max_speed, vm + s.max_speed);
        // Stroke: the distance left to a stop shrinks by at most tau / T of
        // itself per step (T = tau would stop dead at the stop).
        let approach = STROKE_APPROACH_S.max(tau);
        let stroke_lo = ((self.mount - s.stroke - u) / approach).clamp(speed_lo, speed_hi);
        let stroke_hi = ((self.mount + s.stroke - u) / approach).clamp(speed_lo, speed_hi);
        // v' = a - cb F: the upper bound on v' is the lower bound on F.
        let f_lo = (a - stroke_hi) / cb;
        let f_hi = (a - stroke_lo) / cb;
        let mut flags = 0;
        let mut f = f_cmd;
        if f > f_hi {
            f = f_hi;
            // v' at its lower bound: the stroke's if it is tighter.
            flags |= if stroke_lo > speed_lo {
                binding::STROKE
            } else {
                binding::SPEED
            };
        } else if f < f_lo {
            f = f_lo;
            flags |= if stroke_hi < speed_hi {
                binding::STROKE
            } else {
                binding::SPEED
            };
        }
        let kinematic = f;
        if f.abs() > s.max_force {
            f = f.clamp(-s.max_force, s.max_force);
            flags |= binding::FORCE;
        }
        // Power: |F (a_rel - cb F)| <= P, an interval about 0.
        let a_rel = a - vm;
        let p_hi = power_bound(a_rel, cb, s.max_power);
        let p_lo = -power_bound(-a_rel, cb, s.max_power);
        if f > p_hi || f < p_lo {
            f = f.clamp(p_lo, p_hi);
            flags |= binding::POWER;
        }
        if f != kinematic && (f > f_hi || f < f_lo) {
            flags |= binding::OVERRUN;
        }
        self.state.binding = flags;
        f
    }

    /// Records the step's outcome: the top's new velocity `v_new` and
    /// displacement `u_new`, and the force `f` delivered.
    #[inline]
    pub fn record(&mut self, u_new: f64, v_new: f64, f: f64, tau: f64) {
        let x = u_new - self.mount;
        let v = v_new - self.mount_velocity;
        let p = (f * v).abs();
        self.state.stroke_used = x;
        self.state.piston_speed = v;
        self.state.force = f;
        self.state.power = p;
        let s = &mut self.saturation;
        let flags = self.state.binding;
        if flags & binding::STROKE != 0 {
            s.stroke_s += tau;
        }
        if flags & binding::SPEED != 0 {
            s.speed_s += tau;
        }
        if flags & binding::FORCE != 0 {
            s.force_s += tau;
        }
        if flags & binding::POWER != 0 {
            s.power_s += tau;
        }
        if flags & binding::OVERRUN != 0 {
            s.overrun_s += tau;
        }
        if flags != 0 {
            s.any_s += tau;
        }
        s.peak_stroke = s.peak_stroke.max(x.abs());
        self.window_binding |= flags;
        self.window_peak_stroke = self.window_peak_stroke.max(x.abs());
        s.peak_speed = s.peak_speed.max(v.abs());
        s.peak_force = s.peak_force.max(f.abs());
        s.peak_power = s.peak_power.max(p);
    }
}

/// Largest F >= 0 with |F (a - cb F)| <= p on all of [0, F]: the first
/// root of `F (a - cb F) = p` (only when a > 0 and the parabola reaches p)
/// or else of `F (a - cb F) = -p`. Written without cancellation.
#[inline]
fn power_bound(a: f64, cb: f64, p: f64) -> f64 {
    let d = a * a - 4.0 * cb * p;
    if a > 0.0 && d >= 0.0 {
        2.0 * p / (a + d.sqrt())
    } else {
        let r = (a * a + 4.0 * cb * p).sqrt();
        if a >= 0.0 {
            (a + r) / (2.0 * cb)
        } else {
            2.0 * p / (r - a)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn power_bound_is_a_root() {
        for &(a, cb, p) in &[
            (0.3, 4.5e-6, 3e4),
            (-0.3, 4.5e-6, 3e4),
            (0.0, 4.5e-6, 3e4),
            (2.0, 4.5e-6, 3e4),
            (-2.0, 4.5e-6, 3e4),
        ] {
            let f = power_bound(a, cb, p);
            let h = f * (a - cb * f);
            assert!(((h.abs() - p) / p).abs() < 1e-9, "a {a}: F {f} h {h}");
            // Everything below is within the limit.
            for k in 1..100 {
                let g = f * k as f64 / 100.0;
                assert!((g * (a - cb * g)).abs() <= p * (1.0 + 1e-12));
            }
        }
    }
}
