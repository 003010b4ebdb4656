//! `modelDescription.xml` and the instantiation token, from the variable
//! table and the instance's start values.

use std::fmt::Write as _;

use crate::slave::{FmuResult, Slave};
use crate::variables::{Causality, Type, UNITS, VARIABLES};

/// The instantiation token of an FMU of this config and survey: the
/// library refuses to instantiate with resources that are not the ones
/// its XML was written for (FNV-1a 64 of version, config and survey).
pub fn instantiation_token(config_toml: &str, survey_csv: Option<&str>) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        // A separator, so moving bytes between the parts changes the token.
        h ^= 0xff;
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    eat(env!("CARGO_PKG_VERSION").as_bytes());
    eat(config_toml.as_bytes());
    match survey_csv {
        Some(csv) => {
            eat(b"survey");
            eat(csv.as_bytes());
        }
        None => eat(b"no survey"),
    }
    format!("{{surfvib-{}-{h:016x}}}", env!("CARGO_PKG_VERSION"))
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The whole `modelDescription.xml` for the well in `config_toml`.
pub fn model_description(
    config_toml: &str,
    survey_csv: Option<&str>,
    origin: &str,
) -> FmuResult<String> {
    let slave = Slave::new(config_toml, survey_csv, origin)?;
    let token = instantiation_token(config_toml, survey_csv);
    let version = env!("CARGO_PKG_VERSION");
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="3.0" modelName="surfvib" instantiationToken="{token}" description="{}" generationTool="surfvib {version}" version="{version}" variableNamingConvention="flat">"#,
        xml_escape(&format!(
            "Soft-string axial drill-string model with a surface vibrator (surfvib), well of {origin}"
        ))
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{}" canHandleVariableCommunicationStepSize="true" fixedInternalStepSize="{:?}" canGetAndSetFMUState="false" canSerializeFMUState="false" canReturnEarlyAfterIntermediateUpdate="false" hasEventMode="false" providesIntermediateUpdate="false" providesEvaluateDiscreteStates="false"/>"#,
        crate::MODEL_IDENTIFIER,
        slave.default_step_s()
    );
    x.push_str("  <UnitDefinitions>\n");
    for u in UNITS {
        let mut base = String::new();
        for (name, e) in [("kg", u.kg), ("m", u.m), ("s", u.s)] {
            if e != 0 {
                let _ = write!(base, r#" {name}="{e}""#);
            }
        }
        if u.factor != 1.0 {
            let _ = write!(base, r#" factor="{:?}""#, u.factor);
        }
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit{base}/></Unit>"#,
            xml_escape(u.name)
        );
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str("  <LogCategories>\n");
    x.push_str(r#"    <Category name="logStatusError" description="Refused calls and values, with the reason"/>"#);
    x.push('\n');
    x.push_str(
        r#"    <Category name="logEvents" description="Instantiation and the model's time step"/>"#,
    );
    x.push('\n');
    x.push_str("  </LogCategories>\n");
    let _ = writeln!(
        x,
        r#"  <DefaultExperiment startTime="0.0" stopTime="30.0" stepSize="0.001"/>"#
    );
    x.push_str("  <ModelVariables>\n");
    for v in VARIABLES {
        let tag = match v.ty {
            Type::Float64 => "Float64",
            Type::Int32 => "Int32",
            Type::Boolean => "Boolean",
        };
        let mut attrs = format!(
            r#"name="{}" valueReference="{}" causality="{}" variability="{}" description="{}""#,
            v.name,
            v.vr,
            v.causality.name(),
            v.variability,
            xml_escape(v.description)
        );
        if let Some(u) = v.unit {
            let _ = write!(attrs, r#" unit="{}""#, xml_escape(u));
        }
        if let Some((lo, hi)) = slave.input_range(v.vr) {
            let _ = write!(attrs, r#" min="{lo:?}" max="{hi:?}""#);
        }
        if let Some(start) = slave.start_value(v.vr) {
            let _ = write!(attrs, r#" start="{start}""#);
        }
        let _ = writeln!(x, "    <{tag} {attrs}/>");
    }
    x.push_str("  </ModelVariables>\n");
    x.push_str("  <ModelStructure>\n");
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
    {
        let _ = writeln!(x, r#"    <Output valueReference="{}"/>"#, v.vr);
    }
    for v in VARIABLES
        .iter()
        .filter(|v| v.causality == Causality::Output)
    {
        let _ = writeln!(x, r#"    <InitialUnknown valueReference="{}"/>"#, v.vr);
    }
    x.push_str("  </ModelStructure>\n");
    x.push_str("</fmiModelDescription>\n");
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_shared::config::PAPER_TOML;

    #[test]
    fn the_description_declares_every_variable_with_its_unit_and_start() {
        let x = model_description(PAPER_TOML, None, "paper").unwrap();
        for v in VARIABLES {
            assert!(
                x.contains(&format!(r#"name="{}" valueReference="{}""#, v.name, v.vr)),
                "{}",
                v.name
            );
        }
        assert!(x.contains(
            r#"name="amplitude" valueReference="2" causality="input" variability="continuous""#
        ));
        assert!(
            x.contains(r#"unit="kN" min="0.0" max="50.0" start="0.0""#),
            "{x}"
        );
        assert!(x.contains(&instantiation_token(PAPER_TOML, None)));
        assert!(
            x.contains(r#"<Unit name="kN"><BaseUnit kg="1" m="1" s="-2" factor="1000.0"/></Unit>"#)
        );
    }

    #[test]
    fn the_token_depends_on_config_and_survey() {
        let a = instantiation_token(PAPER_TOML, None);
        assert_eq!(a, instantiation_token(PAPER_TOML, None));
        assert_ne!(a, instantiation_token(&format!("{PAPER_TOML}\n"), None));
        assert_ne!(a, instantiation_token(PAPER_TOML, Some("")));
    }
}
