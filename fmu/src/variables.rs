//! The FMU's variables: one table for `modelDescription.xml` and for the
//! getters and setters, so the two cannot disagree.

/// FMI 3.0 variable types the FMU uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    Float64,
    Int32,
    Boolean,
}

/// What the variable is to the importer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Independent,
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn name(self) -> &'static str {
        match self {
            Causality::Independent => "independent",
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

/// The variables' value references.
pub mod vr {
    pub const TIME: u32 = 0;
    pub const ENABLE: u32 = 1;
    pub const AMPLITUDE: u32 = 2;
    pub const FREQUENCY: u32 = 3;
    pub const NOMINAL_WOB: u32 = 4;
    pub const HOOK_LOAD: u32 = 10;
    pub const SURFACE_ACCELERATION: u32 = 11;
    pub const SURFACE_RMS: u32 = 12;
    pub const WOB: u32 = 13;
    pub const ROP: u32 = 14;
    pub const BIT_DEPTH: u32 = 15;
    pub const RMS_MAX: u32 = 16;
    pub const GRADE: u32 = 17;
    pub const SOLVER_STEP: u32 = 20;
}

/// One variable.
#[derive(Debug, Clone, Copy)]
pub struct Variable {
    pub vr: u32,
    pub name: &'static str,
    pub ty: Type,
    pub causality: Causality,
    /// FMI variability: `continuous`, `discrete` or `fixed`.
    pub variability: &'static str,
    /// Unit name from [`UNITS`] (`None`: dimensionless).
    pub unit: Option<&'static str>,
    pub description: &'static str,
}

/// Every variable, in value-reference order.
pub const VARIABLES: &[Variable] = &[
    Variable {
        vr: vr::TIME,
        name: "time",
        ty: Type::Float64,
        causality: Causality::Independent,
        variability: "continuous",
        unit: Some("s"),
        description: "Simulated time",
    },
    Variable {
        vr: vr::ENABLE,
        name: "enable",
        ty: Type::Boolean,
        causality: Causality::Input,
        variability: "discrete",
        unit: None,
        description: "Vibrate at amplitude and frequency (false: no vibration)",
    },
    Variable {
        vr: vr::AMPLITUDE,
        name: "amplitude",
        ty: Type::Float64,
        causality: Causality::Input,
        variability: "continuous",
        unit: Some("kN"),
        description: "Force amplitude of the surface vibrator, held over a communication step",
    },
    Variable {
        vr: vr::FREQUENCY,
        name: "frequency",
        ty: Type::Float64,
        causality: Causality::Input,
        variability: "continuous",
        unit: Some("Hz"),
        description: "Vibrator frequency, held over a communication step (the phase stays continuous)",
    },
    Variable {
        vr: vr::NOMINAL_WOB,
        name: "nominal_wob",
        ty: Type::Float64,
        causality: Causality::Input,
        variability: "continuous",
        unit: Some("kN"),
        description: "Nominal WOB the driller sets (the hook load is reset by eq. 12)",
    },
    Variable {
        vr: vr::HOOK_LOAD,
        name: "hook_load",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("kN"),
        description: "Hook load (upward force on the top of the string)",
    },
    Variable {
        vr: vr::SURFACE_ACCELERATION,
        name: "surface_acceleration",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("m/s2"),
        description: "Axial acceleration of the top of the string",
    },
    Variable {
        vr: vr::SURFACE_RMS,
        name: "surface_rms",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("m/s2"),
        description: "Running RMS of the surface acceleration (the config's rms_window_s)",
    },
    Variable {
        vr: vr::WOB,
        name: "wob",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("kN"),
        description: "True weight on bit",
    },
    Variable {
        vr: vr::ROP,
        name: "rop",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("m/h"),
        description: "Rate of penetration",
    },
    Variable {
        vr: vr::BIT_DEPTH,
        name: "bit_depth",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("m"),
        description: "Bit depth along the hole",
    },
    Variable {
        vr: vr::RMS_MAX,
        name: "rms_max",
        ty: Type::Float64,
        causality: Causality::Output,
        variability: "continuous",
        unit: Some("m/s2"),
        description: "Largest running RMS acceleration along the string",
    },
    Variable {
        vr: vr::GRADE,
        name: "grade",
        ty: Type::Int32,
        causality: Causality::Output,
        variability: "discrete",
        unit: None,
        description: "Vibration grade of rms_max (0..7, the paper's Table 1)",
    },
    Variable {
        vr: vr::SOLVER_STEP,
        name: "solver_step",
        ty: Type::Float64,
        causality: Causality::Parameter,
        variability: "fixed",
        unit: Some("s"),
        description: "The solver's time step inside a communication step (below the CFL limit); a communication step must be a whole number of them",
    },
];

/// The variable with value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// A unit: name and its SI base-unit exponents (kg, m, s) and factor.
#[derive(Debug, Clone, Copy)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub factor: f64,
}

/// The units the variables use, as `<UnitDefinitions>` declares them.
pub const UNITS: &[Unit] = &[
    Unit {
        name: "s",
        kg: 0,
        m: 0,
        s: 1,
        factor: 1.0,
    },
    Unit {
        name: "m",
        kg: 0,
        m: 1,
        s: 0,
        factor: 1.0,
    },
    Unit {
        name: "m/s2",
        kg: 0,
        m: 1,
        s: -2,
        factor: 1.0,
    },
    Unit {
        name: "m/h",
        kg: 0,
        m: 1,
        s: -1,
        factor: 1.0 / 3600.0,
    },
    Unit {
        name: "kN",
        kg: 1,
        m: 1,
        s: -2,
        factor: 1000.0,
    },
    Unit {
        name: "Hz",
        kg: 0,
        m: 0,
        s: -1,
        factor: 1.0,
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_are_unique_and_units_declared() {
        let mut vrs: Vec<u32> = VARIABLES.iter().map(|v| v.vr).collect();
        vrs.sort_unstable();
        vrs.dedup();
        assert_eq!(vrs.len(), VARIABLES.len());
        for v in VARIABLES {
            if let Some(u) = v.unit {
                assert!(UNITS.iter().any(|x| x.name == u), "{}: {u}", v.name);
            }
            assert_eq!(by_vr(v.vr).map(|x| x.name), Some(v.name));
        }
    }

    #[test]
    fn docs_fmu_md_has_a_row_for_every_variable() {
        let doc = include_str!("../../docs/fmu.md");
        for v in VARIABLES {
            let start = format!("| `{}` | {} | {}", v.name, v.vr, v.causality.name());
            let row = doc
                .lines()
                .find(|l| l.starts_with(&start))
                .unwrap_or_else(|| panic!("docs/fmu.md has no row starting {start:?}"));
            let unit = v.unit.map_or("|".to_string(), |u| format!("{u} |"));
            assert!(row.contains(&format!("| {:?} | {unit}", v.ty)), "{row}");
        }
    }
}
