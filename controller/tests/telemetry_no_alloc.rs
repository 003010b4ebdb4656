//! The telemetry channel runs inside the plant's real-time tick: after
//! construction, `tick` and the reads allocate nothing, in every mode and
//! through a dropout. (Its own test binary, with a global allocator that
//! counts the allocations of each thread.)

use surfvib_plant::model::telemetry::{TelemetryChannel, TelemetryConfig};

#[global_allocator]
static GLOBAL: surfvib_testkit::Counting = surfvib_testkit::Counting;

#[test]
fn ticking_never_allocates() {
    for cfg in [
        TelemetryConfig::ideal(),
        TelemetryConfig::wired(),
        TelemetryConfig::mud_pulse(),
    ] {
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        let mut sink = 0.0;
        // This thread's: the harness's own threads may allocate.
        let before = surfvib_testkit::allocations();
        for k in 1..200_000u64 {
            let t = k as f64 * 1e-3;
            tm.set_dropout((50_000..60_000).contains(&k));
            tm.tick(t, 1e5 + (t * 3.0).sin() * 1e4, 2.0);
            sink += tm.wob(t).value + tm.downhole_rms(t).age_s.min(1e3);
        }
        let after = surfvib_testkit::allocations();
        assert!(sink.is_finite());
        assert_eq!(after - before, 0, "{:?} allocated", cfg.mode);
        assert!(tm.delivered_count() > 0);
    }
}
