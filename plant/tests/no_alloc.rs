//! The step loop allocates nothing: a counting global allocator watches
//! thousands of steps of every friction law and normal-force mode.

use surfvib_plant::model::{Model, ModelSpec};
use surfvib_shared::config::{Config, FrictionModel, NormalForce, Vibrator, VibratorModel};

#[global_allocator]
static GLOBAL: surfvib_testkit::Counting = surfvib_testkit::Counting;

#[test]
fn stepping_never_allocates() {
    for law in [
        FrictionModel::Elastoplastic,
        FrictionModel::Dahl,
        FrictionModel::Lugre,
        FrictionModel::Coulomb,
    ] {
        for nf in [NormalForce::Gravity, NormalForce::Full] {
            let mut cfg = Config::paper_default();
            cfg.friction.model = law;
            cfg.friction.normal_force = nf;
            cfg.operation.amplitude_kn = 20.0;
            cfg.operation.frequency_hz = 10.0;
            // The ideal source's path here, the envelope's below.
            cfg.vibrator.model = Some(VibratorModel::Ideal);
            let mut model = Model::new(&ModelSpec::from_config(&cfg, None).unwrap()).unwrap();
            model.step();
            let mut envelope = cfg.clone();
            // The envelope binds here (50 kN at 1 Hz needs ~58 mm of stroke).
            envelope.vibrator = Vibrator {
                stroke_m: 0.03,
                ..Vibrator::default()
            };
            envelope.operation.amplitude_kn = 50.0;
            envelope.operation.frequency_hz = 1.0;
            let mut limited =
                Model::new(&ModelSpec::from_config(&envelope, None).unwrap()).unwrap();
            limited.step();
            let before = surfvib_testkit::all_allocations();
            // Several RMS blocks and windows close in this span.
            model.run_steps(10_000);
            let _ = model.outputs();
            limited.run_steps(10_000);
            let _ = limited.vibrator_saturation();
            let after = surfvib_testkit::all_allocations();
            assert_eq!(
                after - before,
                0,
                "{law:?}/{nf:?} allocated {} times",
                after - before
            );
        }
    }
}
