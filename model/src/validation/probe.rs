//! A run that records what the trend checks need to explain themselves: WOB
//! statistics and its slow part, the fluctuation period, how fast the string
//! moves (against the Dahl switch speed), and the mean wall friction.

use crate::Model;

/// Node speeds below this count as stuck, m/s (the Karnopp window).
pub const STUCK_SPEED: f64 = 1e-4;

/// WOB whose std is below this fraction of its mean is steady: no period.
pub const STEADY: f64 = 0.005;

/// Samples of WOB for the fluctuation analysis are taken this often, s.
const SAMPLE_INTERVAL: f64 = 0.01;

/// Block length of the slow (low-passed) WOB, s.
const SLOW_BLOCK: f64 = 1.0;

/// What a probed run measured after the settle time (SI).
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    pub wob_mean: f64,
    pub wob_std: f64,
    pub wob_min: f64,
    pub wob_max: f64,
    /// Standard deviation of 1 s means of WOB (the ripple of an excitation of
    /// 1 Hz or more averages out), N.
    pub wob_slow_std: f64,
    /// Mean period of the WOB fluctuation, s, from hysteresis crossings of
    /// mean +- std/2 of the 10 ms samples; `None` with fewer than two
    /// crossings or when the std is below [`STEADY`] of the mean (steady WOB).
    pub fluctuation_period: Option<f64>,
    /// Cycles counted for `fluctuation_period`.
    pub fluctuation_cycles: usize,
    pub rop_mean: f64,
    pub hook_load_mean: f64,
    /// Mean of the total wall friction (sum over nodes, uphole positive), N.
    pub friction_mean: f64,
    /// Largest |v| of any node, m/s.
    pub max_speed: f64,
    /// Fraction of (node, step) samples of nodes with wall contact moving at
    /// |v| >= the Dahl switch speed.
    pub fast_fraction: f64,
    /// Fraction of (node, step) samples of nodes with wall contact at |v| < [`STUCK_SPEED`].
    pub stuck_fraction: f64,
    /// Fraction of (node, step) samples of nodes with wall contact moving
    /// uphole at |v| >= [`STUCK_SPEED`] (friction then points downhole).
    pub reversed_fraction: f64,
    pub off_bottom_fraction: f64,
    /// Statistics window, s.
    pub window: f64,
}

/// Runs `model` for `duration` s and measures after `settle` s. `v_switch`
/// is the speed counted in `fast_fraction` (the Dahl v_cri). The sensors are
/// armed at the settle time, as [`crate::offline::run`] does.
pub fn probe(model: &mut Model, duration: f64, settle: f64, v_switch: f64) -> Probe {
    let dt = model.dt();
    let total = (duration / dt).round() as u64;
    let settle_steps = ((settle / dt).round() as u64).min(total);
    let sample_every = ((SAMPLE_INTERVAL / dt).round() as u64).max(1);
    let block_steps = ((SLOW_BLOCK / dt).round() as u64).max(1);
    let contact: Vec<bool> = model
        .grid()
        .gravity_normal
        .iter()
        .map(|&g| g > 0.0)
        .collect();
    let contact_nodes = contact.iter().filter(|&&c| c).count().max(1);

    let (mut n, mut mean, mut m2) = (0u64, 0.0f64, 0.0f64);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let (mut rop, mut hook, mut fric) = (0.0, 0.0, 0.0);
    let (mut max_speed, mut fast, mut stuck, mut off) = (0.0f64, 0u64, 0u64, 0u64);
    let mut reversed = 0u64;
    let mut samples = Vec::new();
    let mut blocks = Vec::new();
    let mut block = (0.0, 0u64);
    if settle_steps == 0 {
        model.arm_sensors();
    }
    for k in 1..=total {
        model.step();
        if k == settle_steps {
            model.arm_sensors();
        }
        if k <= settle_steps {
            continue;
        }
        let o = model.outputs();
        n += 1;
        let d = o.wob - mean;
        mean += d / n as f64;
        m2 += d * (o.wob - mean);
        lo = lo.min(o.wob);
        hi = hi.max(o.wob);
        rop += o.rop;
        hook += o.hook_load;
        off += u64::from(o.off_bottom);
        fric += model.applied_friction().iter().sum::<f64>();
        for (&v, &c) in model.velocity().iter().zip(&contact) {
            let s = v.abs();
            max_speed = max_speed.max(s);
            if c {
                fast += u64::from(s >= v_switch);
                stuck += u64::from(s < STUCK_SPEED);
                reversed += u64::from(v <= -STUCK_SPEED);
            }
        }
        if k % sample_every == 0 {
            samples.push(o.wob);
        }
        block.0 += o.wob;
        block.1 += 1;
        if block.1 == block_steps {
            blocks.push(block.0 / block.1 as f64);
            block = (0.0, 0);
        }
    }
    let nf = n.max(1) as f64;
    let std = (m2 / nf).sqrt();
    let (period, cycles) = fluctuation(&samples, mean, std, sample_every as f64 * dt);
    let slow_std = if blocks.len() >= 2 {
        let bm = blocks.iter().sum::<f64>() / blocks.len() as f64;
        (blocks.iter().map(|b| (b - bm) * (b - bm)).sum::<f64>() / blocks.len() as f64).sqrt()
    } else {
        0.0
    };
    let node_samples = nf * contact_nodes as f64;
    Probe {
        wob_mean: mean,
        wob_std: std,
        wob_min: lo,
        wob_max: hi,
        wob_slow_std: slow_std,
        fluctuation_period: period,
        fluctuation_cycles: cycles,
        rop_mean: rop / nf,
        hook_load_mean: hook / nf,
        friction_mean: fric / nf,
        max_speed,
        fast_fraction: fast as f64 / node_samples,
        stuck_fraction: stuck as f64 / node_samples,
        reversed_fraction: reversed as f64 / node_samples,
        off_bottom_fraction: off as f64 / nf,
        window: (total - settle_steps) as f64 * dt,
    }
}

/// Mean period between upward crossings of `mean + std/2` that follow a
/// visit below `mean - std/2` (a Schmitt trigger: noise well below the std
/// does not count).
fn fluctuation(samples: &[f64], mean: f64, std: f64, interval: f64) -> (Option<f64>, usize) {
    if std <= STEADY * mean.abs() || samples.len() < 3 {
        return (None, 0);
    }
    let (up, down) = (mean + 0.5 * std, mean - 0.5 * std);
    let mut armed = false;
    let mut crossings = Vec::new();
    for (i, &w) in samples.iter().enumerate() {
        if w < down {
            armed = true;
        } else if armed && w > up {
            armed = false;
            crossings.push(i as f64 * interval);
        }
    }
    let cycles = crossings.len().saturating_sub(1);
    if cycles >= 1 {
        let span = crossings[crossings.len() - 1] - crossings[0];
        (Some(span / cycles as f64), cycles)
    } else {
        (None, 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fluctuation_of_a_sine() {
        let dt = 0.01;
        let s: Vec<f64> = (0..10_000)
            .map(|i| (std::f64::consts::TAU * 0.5 * i as f64 * dt).sin())
            .collect();
        let (p, c) = fluctuation(&s, 0.0, std::f64::consts::FRAC_1_SQRT_2, dt);
        assert!((p.unwrap() - 2.0).abs() < 0.02, "{p:?}");
        assert!(c >= 48);
    }
}
