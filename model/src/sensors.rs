//! Acceleration sensors along the string: running RMS over a window and the
//! peak magnitude, per node.
//!
//! The solver adds each step's squared acceleration into per-node block sums
//! and tracks |a| maxima inside its node loop; the block's sum of a itself is
//! the velocity change over the block divided by tau, so it costs nothing per
//! step. Every `block_steps`
//! steps the block is closed into a ring holding one window, and the running
//! RMS is recomputed from the ring (never by subtracting old blocks, so no
//! rounding drift accumulates over a long run). The window slides in block
//! steps (window / 20).
//!
//! The RMS is that of the acceleration about its window mean (the AC RMS):
//! downhole vibration tools high-pass the signal before taking the RMS, and the
//! slow mean (a velocity change over the window) is not vibration.

use crate::solver::Simd;

/// Blocks per RMS window: the window slides in steps of 1/20 of its length.
const BLOCKS_PER_WINDOW: usize = 20;

/// Nodes whose window sums are added up together, block by block: their
/// sums stay in registers over the whole ring (16 f64: four AVX2 vectors
/// each for the sum and the sum of squares) instead of going to memory
/// once per block. Each node's sum still adds the blocks in ring order, so
/// the RMS is the same to the bit.
const WINDOW_NODES: usize = 16;

#[derive(Debug, Clone)]
pub struct Accelerometers {
    n: usize,
    block_steps: usize,
    blocks: usize,
    step_in_block: usize,
    ring_pos: usize,
    ring_filled: usize,
    /// Velocities when the current block opened.
    block_start_velocity: Vec<f64>,
    /// Current block: sum of a^2, per node.
    pub(crate) block_sum_sq: Vec<f64>,
    /// Peak |a| since the last `arm`, per node, m/s^2.
    pub(crate) peak_abs: Vec<f64>,
    ring_sum: Vec<f64>,
    ring_sum_sq: Vec<f64>,
    window_rms: Vec<f64>,
    armed: bool,
    /// Number of times the running RMS was recomputed (a block closed).
    updates: u64,
    peak_window_rms: Vec<f64>,
    total_sum: Vec<f64>,
    total_sum_sq: Vec<f64>,
    total_samples: u64,
}

impl Accelerometers {
    /// Sensors for `n` nodes, a window of `window` s at time step `dt` s.
    /// Solver steps in the running-RMS window as built (the asked window
    /// rounded to whole blocks of whole steps).
    pub fn window_steps(&self) -> usize {
        self.block_steps * self.blocks
    }

    pub fn new(n: usize, window: f64, dt: f64) -> Accelerometers {
        let block_steps = ((window / BLOCKS_PER_WINDOW as f64 / dt).round() as usize).max(1);
        let blocks = ((window / (block_steps as f64 * dt)).round() as usize).max(1);
        Accelerometers {
            n,
            block_steps,
            blocks,
            step_in_block: 0,
            ring_pos: 0,
            ring_filled: 0,
            block_start_velocity: vec![0.0; n],
            block_sum_sq: vec![0.0; n],
            peak_abs: vec![0.0; n],
            ring_sum: vec![0.0; n * blocks],
            ring_sum_sq: vec![0.0; n * blocks],
            window_rms: vec![0.0; n],
            armed: true,
            updates: 0,
            peak_window_rms: vec![0.0; n],
            total_sum: vec![0.0; n],
            total_sum_sq: vec![0.0; n],
            total_samples: 0,
        }
    }

    /// Starts the statistics (peaks, overall RMS) afresh, e.g. after a settle time.
    pub fn arm(&mut self) {
        self.armed = true;
        self.peak_abs.fill(0.0);
        self.peak_window_rms.fill(0.0);
        self.total_sum.fill(0.0);
        self.total_sum_sq.fill(0.0);
        self.total_samples = 0;
    }

    /// Counts one solver step (`velocity`: the node velocities after it);
    /// closes the block when it is full. Returns true when the running RMS
    /// was updated.
    #[inline]
    pub fn end_step(&mut self, velocity: &[f64], inv_dt: f64, simd: Simd) -> bool {
        self.step_in_block += 1;
        if self.step_in_block < self.block_steps {
            return false;
        }
        match simd {
            // SAFETY: the solver only chooses `Simd::Avx512` and `Simd::Avx2`
            // when the CPU reports those features (`Simd::detect`).
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { self.close_block_avx512(velocity, inv_dt) },
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { self.close_block_avx2(velocity, inv_dt) },
            _ => self.close_block(velocity, inv_dt),
        }
        true
    }

    // The block close in the solver's widths: as the node loop, the same
    // IEEE operations in the same order in every copy, so the same bits.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq")]
    #[inline(never)]
    unsafe fn close_block_avx512(&mut self, velocity: &[f64], inv_dt: f64) {
        self.close_block(velocity, inv_dt);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn close_block_avx2(&mut self, velocity: &[f64], inv_dt: f64) {
        self.close_block(velocity, inv_dt);
    }

    #[inline(always)]
    fn close_block(&mut self, velocity: &[f64], inv_dt: f64) {
        let n = self.n;
        self.updates += 1;
        let base = self.ring_pos * n;
        let slot_sum = &mut self.ring_sum[base..base + n];
        for ((sum, &v), &v0) in slot_sum
            .iter_mut()
            .zip(velocity)
            .zip(&self.block_start_velocity)
        {
            *sum = (v - v0) * inv_dt;
        }
        self.block_start_velocity.copy_from_slice(velocity);
        self.ring_sum_sq[base..base + n].copy_from_slice(&self.block_sum_sq);
        if self.armed {
            let slot_sum = &self.ring_sum[base..base + n];
            for (total, &s) in self.total_sum.iter_mut().zip(slot_sum) {
                *total += s;
            }
            for (total, &s) in self.total_sum_sq.iter_mut().zip(&self.block_sum_sq) {
                *total += s;
            }
            self.total_samples += self.block_steps as u64;
        }
        self.block_sum_sq.fill(0.0);
        self.step_in_block = 0;
        self.ring_pos = (self.ring_pos + 1) % self.blocks;
        self.ring_filled = (self.ring_filled + 1).min(self.blocks);

        // Recompute the window from the ring: no running subtraction, no drift.
        let samples = (self.ring_filled * self.block_steps) as f64;
        let full_window = self.armed && self.ring_filled == self.blocks;
        let mut start = 0;
        while start + WINDOW_NODES <= n {
            self.window_nodes::<WINDOW_NODES>(start, samples, full_window);
            start += WINDOW_NODES;
        }
        while start < n {
            self.window_nodes::<1>(start, samples, full_window);
            start += 1;
        }
    }

    /// The running RMS of nodes `start..start + L` from the filled ring
    /// slots, each node's blocks added in slot order.
    #[inline(always)]
    fn window_nodes<const L: usize>(&mut self, start: usize, samples: f64, full_window: bool) {
        let n = self.n;
        let mut sum = [0.0f64; L];
        let mut sum_sq = [0.0f64; L];
        for b in 0..self.ring_filled {
            let row = b * n + start;
            let s: &[f64; L] = self.ring_sum[row..row + L].try_into().expect("L nodes");
            let q: &[f64; L] = self.ring_sum_sq[row..row + L].try_into().expect("L nodes");
            for i in 0..L {
                sum[i] += s[i];
                sum_sq[i] += q[i];
            }
        }
        let rms_out = &mut self.window_rms[start..start + L];
        let peak_out = &mut self.peak_window_rms[start..start + L];
        for i in 0..L {
            let m = sum[i] / samples;
            let rms = (sum_sq[i] / samples - m * m).max(0.0).sqrt();
            rms_out[i] = rms;
            if full_window {
                peak_out[i] = peak_out[i].max(rms);
            }
        }
    }

    /// How many times the running RMS has been recomputed: readers that scan
    /// it can skip ticks on which it did not change.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Running RMS per node, m/s^2 (about the window mean).
    pub fn window_rms(&self) -> &[f64] {
        &self.window_rms
    }

    /// Largest running RMS per node since `arm`, m/s^2.
    pub fn peak_window_rms(&self) -> &[f64] {
        &self.peak_window_rms
    }

    /// Peak |a| per node since `arm`, m/s^2.
    pub fn peak_abs(&self) -> &[f64] {
        &self.peak_abs
    }

    /// Overall RMS per node since `arm` (about the overall mean), m/s^2.
    pub fn overall_rms(&self) -> Vec<f64> {
        let n = self.total_samples.max(1) as f64;
        (0..self.n)
            .map(|p| {
                let mean = self.total_sum[p] / n;
                (self.total_sum_sq[p] / n - mean * mean).max(0.0).sqrt()
            })
            .collect()
    }

    /// The window actually used, s (a whole number of blocks).
    pub fn window(&self, dt: f64) -> f64 {
        (self.blocks * self.block_steps) as f64 * dt
    }
}
