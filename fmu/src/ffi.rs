//! The FMI 3.0 C API, by hand against the standard's `fmi3Functions.h`.
//!
//! Every function the standard names is exported, so an importer that
//! looks them all up at load finds them; those of model exchange,
//! scheduled execution, clocks, FMU states and the types this FMU has no
//! variables of return `fmi3Error` with a logged reason. Every entry point
//! checks its pointers and catches panics: a panic becomes `fmi3Fatal`
//! (or a null instance) and a logged message, never an unwind into C.

#![allow(non_snake_case)]
// The importer owns the pointers; each function checks them for null and
// trusts the standard for the lengths.
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use crate::description::instantiation_token;
use crate::slave::{FmuError, FmuResult, Slave};

/// `fmi3Status`.
pub type Status = i32;
pub const OK: Status = 0;
pub const WARNING: Status = 1;
pub const ERROR: Status = 3;
pub const FATAL: Status = 4;

/// `fmi3LogMessageCallback`.
pub type LogMessage = Option<
    unsafe extern "C" fn(
        env: *mut c_void,
        status: Status,
        category: *const c_char,
        msg: *const c_char,
    ),
>;

/// One instance behind an `fmi3Instance` pointer.
pub struct Instance {
    slave: Slave,
    name: String,
    env: *mut c_void,
    log: LogMessage,
    debug: bool,
}

impl Instance {
    fn log(&self, status: Status, category: &str, msg: &str) {
        log_to(self.log, self.env, &self.name, status, category, msg);
    }
}

/// Calls the importer's logger (if it gave one) with `name: msg`.
fn log_to(
    log: LogMessage,
    env: *mut c_void,
    name: &str,
    status: Status,
    category: &str,
    msg: &str,
) {
    let Some(f) = log else { return };
    let text = format!("{name}: {msg}");
    let (Ok(cat), Ok(text)) = (
        CString::new(category),
        CString::new(text.replace('\0', " ")),
    ) else {
        return;
    };
    // SAFETY: the importer's callback, with NUL-terminated strings that
    // live until it returns.
    unsafe { f(env, status, cat.as_ptr(), text.as_ptr()) };
}

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic".into())
}

/// Runs `f` on the instance: an error is logged and `fmi3Error`, a panic
/// `fmi3Fatal`.
unsafe fn with(
    instance: *mut c_void,
    call: &str,
    f: impl FnOnce(&mut Instance) -> FmuResult<()>,
) -> Status {
    if instance.is_null() {
        return ERROR;
    }
    // SAFETY: a pointer this library returned from fmi3InstantiateCoSimulation.
    let inst = unsafe { &mut *(instance as *mut Instance) };
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(())) => OK,
        Ok(Err(e)) => {
            inst.log(ERROR, "logStatusError", &format!("{call}: {e}"));
            ERROR
        }
        Err(p) => {
            let why = panic_text(p.as_ref());
            inst.log(
                FATAL,
                "logStatusError",
                &format!("{call}: internal error: {why}"),
            );
            FATAL
        }
    }
}

unsafe fn text(p: *const c_char, what: &str) -> FmuResult<String> {
    if p.is_null() {
        return Err(FmuError(format!("{what} is NULL")));
    }
    // SAFETY: the standard's strings are NUL-terminated.
    let s = unsafe { CStr::from_ptr(p) };
    s.to_str()
        .map(str::to_string)
        .map_err(|_| FmuError(format!("{what} is not UTF-8")))
}

/// The importer's arrays as slices (both lengths must agree: every
/// variable is a scalar).
unsafe fn pairs<'a, T>(
    vrs: *const u32,
    nvr: usize,
    values: *const T,
    nvalues: usize,
) -> FmuResult<(&'a [u32], usize)> {
    if nvr != nvalues {
        return Err(FmuError(format!(
            "{nvr} value references but {nvalues} values: every variable is a scalar"
        )));
    }
    if nvr == 0 {
        return Ok((&[], 0));
    }
    if vrs.is_null() || values.is_null() {
        return Err(FmuError("a NULL array".into()));
    }
    // SAFETY: the importer passes arrays of the lengths it gives.
    Ok((unsafe { std::slice::from_raw_parts(vrs, nvr) }, nvr))
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: *mut c_void,
    logging_on: bool,
    _n_categories: usize,
    _categories: *const *const c_char,
) -> Status {
    unsafe {
        with(instance, "fmi3SetDebugLogging", |i| {
            i.debug = logging_on;
            Ok(())
        })
    }
}

/// Reads `resources/config.toml` (and the survey) and checks the token.
unsafe fn new_instance(
    name: *const c_char,
    token: *const c_char,
    resource_path: *const c_char,
) -> FmuResult<(String, Slave)> {
    let name = unsafe { text(name, "instanceName") }.unwrap_or_else(|_| "surfvib".into());
    let token = unsafe { text(token, "instantiationToken") }?;
    let dir = PathBuf::from(unsafe {
        text(
            resource_path,
            "resourcePath (the FMU's resources/ directory)",
        )
    }?);
    let read = |file: &str| std::fs::read_to_string(dir.join(file));
    let config = read(crate::CONFIG_FILE).map_err(|e| {
        FmuError(format!(
            "cannot read {}: {e}",
            dir.join(crate::CONFIG_FILE).display()
        ))
    })?;
    let survey = read(crate::SURVEY_FILE).ok();
    let expected = instantiation_token(&config, survey.as_deref());
    if token != expected {
        return Err(FmuError(format!(
            "instantiationToken {token} is not this FMU's {expected}: modelDescription.xml and resources/ do not belong together"
        )));
    }
    let origin = format!("resources/{}", crate::CONFIG_FILE);
    Ok((name, Slave::new(&config, survey.as_deref(), &origin)?))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instance_name: *const c_char,
    instantiation_token: *const c_char,
    resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    _event_mode_used: bool,
    _early_return_allowed: bool,
    _required_intermediate_variables: *const u32,
    _n_required_intermediate_variables: usize,
    instance_environment: *mut c_void,
    log_message: LogMessage,
    _intermediate_update: *const c_void,
) -> *mut c_void {
    let made = catch_unwind(AssertUnwindSafe(|| unsafe {
        new_instance(instance_name, instantiation_token, resource_path)
    }));
    let report = |msg: String| {
        log_to(
            log_message,
            instance_environment,
            "surfvib",
            ERROR,
            "logStatusError",
            &msg,
        );
    };
    match made {
        Ok(Ok((name, slave))) => {
            let inst = Instance {
                slave,
                name,
                env: instance_environment,
                log: log_message,
                debug: logging_on,
            };
            if inst.debug {
                inst.log(
                    OK,
                    "logEvents",
                    &format!(
                        "instantiated; solver step {} s",
                        inst.slave.default_step_s()
                    ),
                );
            }
            Box::into_raw(Box::new(inst)) as *mut c_void
        }
        Ok(Err(e)) => {
            report(format!("fmi3InstantiateCoSimulation: {e}"));
            std::ptr::null_mut()
        }
        Err(p) => {
            report(format!(
                "fmi3InstantiateCoSimulation: internal error: {}",
                panic_text(p.as_ref())
            ));
            std::ptr::null_mut()
        }
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: *mut c_void) {
    if instance.is_null() {
        return;
    }
    // SAFETY: a pointer this library made with Box::into_raw, freed once.
    let _ = catch_unwind(|| drop(unsafe { Box::from_raw(instance as *mut Instance) }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: *mut c_void,
    _tolerance_defined: bool,
    _tolerance: f64,
    start_time: f64,
    _stop_time_defined: bool,
    _stop_time: f64,
) -> Status {
    unsafe {
        with(instance, "fmi3EnterInitializationMode", |i| {
            i.slave.enter_initialization(start_time)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: *mut c_void) -> Status {
    unsafe {
        with(instance, "fmi3ExitInitializationMode", |i| {
            i.slave.exit_initialization()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: *mut c_void) -> Status {
    unsafe { with(instance, "fmi3Terminate", |i| i.slave.terminate()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: *mut c_void) -> Status {
    unsafe {
        with(instance, "fmi3Reset", |i| {
            i.slave.reset();
            Ok(())
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: *mut c_void,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: bool,
    event_handling_needed: *mut bool,
    terminate_simulation: *mut bool,
    early_return: *mut bool,
    last_successful_time: *mut f64,
) -> Status {
    unsafe {
        with(instance, "fmi3DoStep", |i| {
            let r = i
                .slave
                .do_step(current_communication_point, communication_step_size);
            let flags = [
                (event_handling_needed, false),
                (early_return, false),
                (
                    terminate_simulation,
                    i.slave.state() == crate::slave::State::Terminated,
                ),
            ];
            for (p, v) in flags {
                if !p.is_null() {
                    // SAFETY: the importer's out-parameters.
                    *p = v;
                }
            }
            if !last_successful_time.is_null() {
                *last_successful_time = i.slave.time_s();
            }
            r
        })
    }
}

/// The getters of the types this FMU has variables of: each value
/// reference read in turn from the slave's typed getter.
macro_rules! getters {
    ($($name:ident: $t:ty => $get:ident,)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: *mut c_void, vrs: *const u32, nvr: usize, values: *mut $t, nvalues: usize,
        ) -> Status {
            unsafe {
                with(instance, stringify!($name), |i| {
                    let (vrs, n) = pairs(vrs, nvr, values, nvalues)?;
                    for (k, &r) in vrs.iter().enumerate().take(n) {
                        *values.add(k) = i.slave.$get(r)?;
                    }
                    Ok(())
                })
            }
        }
    )*};
}

/// The setters: each value set in turn; the first refusal stops the call.
macro_rules! setters {
    ($($name:ident: $t:ty => $set:ident,)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: *mut c_void, vrs: *const u32, nvr: usize, values: *const $t, nvalues: usize,
        ) -> Status {
            unsafe {
                with(instance, stringify!($name), |i| {
                    let (vrs, n) = pairs(vrs, nvr, values, nvalues)?;
                    for (k, &r) in vrs.iter().enumerate().take(n) {
                        i.slave.$set(r, *values.add(k))?;
                    }
                    Ok(())
                })
            }
        }
    )*};
}

getters! {
    fmi3GetFloat64: f64 => get_float64,
    fmi3GetInt32: i32 => get_int32,
    fmi3GetBoolean: bool => get_boolean,
}

setters! {
    fmi3SetFloat64: f64 => set_float64,
    fmi3SetBoolean: bool => set_boolean,
}

/// Getters and setters of the types this FMU has no variables of: fine
/// for no value references, an error naming the type otherwise.
macro_rules! no_variables_of {
    ($($get:ident / $set:ident: $t:ty,)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $get(
            instance: *mut c_void, _vrs: *const u32, nvr: usize, _values: *mut $t, _nvalues: usize,
        ) -> Status {
            unsafe { with(instance, stringify!($get), |_| none_of(nvr, stringify!($t))) }
        }
        #[no_mangle]
        pub unsafe extern "C" fn $set(
            instance: *mut c_void, _vrs: *const u32, nvr: usize, _values: *const $t, _nvalues: usize,
        ) -> Status {
            unsafe { with(instance, stringify!($set), |_| none_of(nvr, stringify!($t))) }
        }
    )*};
}

fn none_of(nvr: usize, ty: &str) -> FmuResult<()> {
    if nvr == 0 {
        Ok(())
    } else {
        Err(FmuError(format!(
            "this FMU has no variables of C type {ty} (only Float64, Int32 and Boolean)"
        )))
    }
}

no_variables_of! {
    fmi3GetFloat32 / fmi3SetFloat32: f32,
    fmi3GetInt8 / fmi3SetInt8: i8,
    fmi3GetUInt8 / fmi3SetUInt8: u8,
    fmi3GetInt16 / fmi3SetInt16: i16,
    fmi3GetUInt16 / fmi3SetUInt16: u16,
    fmi3GetUInt32 / fmi3SetUInt32: u32,
    fmi3GetInt64 / fmi3SetInt64: i64,
    fmi3GetUInt64 / fmi3SetUInt64: u64,
    fmi3GetString / fmi3SetString: *const c_char,
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(
    instance: *mut c_void,
    vrs: *const u32,
    nvr: usize,
    _values: *const i32,
    nvalues: usize,
) -> Status {
    unsafe {
        with(instance, "fmi3SetInt32", |_| {
            let (vrs, _) = pairs(vrs, nvr, _values, nvalues)?;
            match vrs.first() {
                None => Ok(()),
                Some(r) => Err(FmuError(format!(
                    "value reference {r}: the only Int32 variable, grade, is an output and cannot be set"
                ))),
            }
        })
    }
}

/// Functions of interfaces and capabilities this FMU does not declare:
/// each logs that and returns `fmi3Error`.
macro_rules! not_supported {
    ($($name:ident($($arg:ident: $t:ty),*),)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: *mut c_void, $($arg: $t),*) -> Status {
            $(let _ = $arg;)*
            unsafe {
                with(instance, stringify!($name), |_| Err(FmuError(
                    "not supported: this FMU is co-simulation only, without event mode, clocks, FMU states or derivatives".into()
                )))
            }
        }
    )*};
}

not_supported! {
    fmi3GetBinary(a: *const u32, b: usize, c: *mut usize, d: *mut *const u8, e: usize),
    fmi3SetBinary(a: *const u32, b: usize, c: *const usize, d: *const *const u8, e: usize),
    fmi3GetClock(a: *const u32, b: usize, c: *mut bool),
    fmi3SetClock(a: *const u32, b: usize, c: *const bool),
    fmi3GetNumberOfVariableDependencies(a: u32, b: *mut usize),
    fmi3GetVariableDependencies(a: u32, b: *mut usize, c: *mut u32, d: *mut usize, e: *mut i32, f: usize),
    fmi3GetFMUState(a: *mut *mut c_void),
    fmi3SetFMUState(a: *mut c_void),
    fmi3FreeFMUState(a: *mut *mut c_void),
    fmi3SerializedFMUStateSize(a: *mut c_void, b: *mut usize),
    fmi3SerializeFMUState(a: *mut c_void, b: *mut u8, c: usize),
    fmi3DeserializeFMUState(a: *const u8, b: usize, c: *mut *mut c_void),
    fmi3GetDirectionalDerivative(a: *const u32, b: usize, c: *const u32, d: usize, e: *const f64, f: usize, g: *mut f64, h: usize),
    fmi3GetAdjointDerivative(a: *const u32, b: usize, c: *const u32, d: usize, e: *const f64, f: usize, g: *mut f64, h: usize),
    fmi3EnterConfigurationMode(),
    fmi3ExitConfigurationMode(),
    fmi3GetIntervalDecimal(a: *const u32, b: usize, c: *mut f64, d: *mut i32),
    fmi3GetIntervalFraction(a: *const u32, b: usize, c: *mut u64, d: *mut u64, e: *mut i32),
    fmi3GetShiftDecimal(a: *const u32, b: usize, c: *mut f64),
    fmi3GetShiftFraction(a: *const u32, b: usize, c: *mut u64, d: *mut u64),
    fmi3SetIntervalDecimal(a: *const u32, b: usize, c: *const f64),
    fmi3SetIntervalFraction(a: *const u32, b: usize, c: *const u64, d: *const u64),
    fmi3SetShiftDecimal(a: *const u32, b: usize, c: *const f64),
    fmi3SetShiftFraction(a: *const u32, b: usize, c: *const u64, d: *const u64),
    fmi3EvaluateDiscreteStates(),
    fmi3UpdateDiscreteStates(a: *mut bool, b: *mut bool, c: *mut bool, d: *mut bool, e: *mut bool, f: *mut f64),
    fmi3EnterEventMode(),
    fmi3EnterContinuousTimeMode(),
    fmi3CompletedIntegratorStep(a: bool, b: *mut bool, c: *mut bool),
    fmi3SetTime(a: f64),
    fmi3SetContinuousStates(a: *const f64, b: usize),
    fmi3GetContinuousStateDerivatives(a: *mut f64, b: usize),
    fmi3GetEventIndicators(a: *mut f64, b: usize),
    fmi3GetContinuousStates(a: *mut f64, b: usize),
    fmi3GetNominalsOfContinuousStates(a: *mut f64, b: usize),
    fmi3GetNumberOfEventIndicators(a: *mut usize),
    fmi3GetNumberOfContinuousStates(a: *mut usize),
    fmi3EnterStepMode(),
    fmi3GetOutputDerivatives(a: *const u32, b: usize, c: *const i32, d: *mut f64, e: usize),
    fmi3ActivateModelPartition(a: u32, b: f64),
}

/// Model exchange and scheduled execution are not offered: no instance.
#[no_mangle]
pub extern "C" fn fmi3InstantiateModelExchange(
    _name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _env: *mut c_void,
    _log: LogMessage,
) -> *mut c_void {
    std::ptr::null_mut()
}

#[no_mangle]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _name: *const c_char,
    _token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    _logging_on: bool,
    _env: *mut c_void,
    _log: LogMessage,
    _clock_update: *const c_void,
    _lock: *const c_void,
    _unlock: *const c_void,
) -> *mut c_void {
    std::ptr::null_mut()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;
    use surfvib_shared::config::PAPER_TOML;

    static LOGGED: Mutex<Vec<(Status, String)>> = Mutex::new(Vec::new());

    unsafe extern "C" fn logger(
        _env: *mut c_void,
        status: Status,
        _cat: *const c_char,
        msg: *const c_char,
    ) {
        let m = unsafe { CStr::from_ptr(msg) }
            .to_string_lossy()
            .into_owned();
        LOGGED.lock().unwrap().push((status, m));
    }

    fn resources(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("surfvib-fmu-{}-{name}/", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(crate::CONFIG_FILE), PAPER_TOML).unwrap();
        d
    }

    fn instantiate(dir: &std::path::Path, token: &str) -> *mut c_void {
        let path = CString::new(dir.to_str().unwrap()).unwrap();
        let token = CString::new(token).unwrap();
        unsafe {
            fmi3InstantiateCoSimulation(
                c"test".as_ptr(),
                token.as_ptr(),
                path.as_ptr(),
                false,
                false,
                false,
                false,
                std::ptr::null(),
                0,
                std::ptr::null_mut(),
                Some(logger),
                std::ptr::null(),
            )
        }
    }

    #[test]
    fn the_c_api_steps_reads_and_refuses_with_logged_reasons() {
        let dir = resources("api");
        assert!(instantiate(&dir, "{wrong}").is_null());
        assert!(LOGGED
            .lock()
            .unwrap()
            .iter()
            .any(|(_, m)| m.contains("instantiationToken")));
        let i = instantiate(&dir, &instantiation_token(PAPER_TOML, None));
        assert!(!i.is_null());
        unsafe {
            assert_eq!(
                fmi3EnterInitializationMode(i, false, 0.0, 0.0, false, 0.0),
                OK
            );
            assert_eq!(fmi3ExitInitializationMode(i), OK);
            let (mut ev, mut term, mut early, mut last) = (true, true, true, -1.0);
            assert_eq!(
                fmi3DoStep(i, 0.0, 1e-3, true, &mut ev, &mut term, &mut early, &mut last),
                OK
            );
            assert!(!ev && !term && !early && last == 1e-3, "{last}");
            // Half a solver step: refused, logged, nothing changes.
            assert_eq!(
                fmi3DoStep(i, 1e-3, 2.5e-4, true, &mut ev, &mut term, &mut early, &mut last),
                ERROR
            );
            let vrs = [crate::variables::vr::WOB, crate::variables::vr::TIME];
            let mut out = [0.0; 2];
            assert_eq!(fmi3GetFloat64(i, vrs.as_ptr(), 2, out.as_mut_ptr(), 2), OK);
            assert!(out[0] > 0.0 && out[1] == 1e-3, "{out:?}");
            assert_eq!(
                fmi3GetFloat64(i, vrs.as_ptr(), 2, out.as_mut_ptr(), 1),
                ERROR
            );
            let nan = [f64::NAN];
            let amp = [crate::variables::vr::AMPLITUDE];
            assert_eq!(fmi3SetFloat64(i, amp.as_ptr(), 1, nan.as_ptr(), 1), ERROR);
            assert_eq!(
                fmi3GetFloat32(i, std::ptr::null(), 0, std::ptr::null_mut(), 0),
                OK
            );
            assert_eq!(fmi3EnterEventMode(i), ERROR);
            assert_eq!(
                fmi3GetFloat64(std::ptr::null_mut(), vrs.as_ptr(), 1, out.as_mut_ptr(), 1),
                ERROR
            );
            assert_eq!(fmi3Terminate(i), OK);
            fmi3FreeInstance(i);
        }
        let logged = LOGGED.lock().unwrap();
        for needle in [
            "communicationStepSize",
            "amplitude = NaN",
            "not supported",
            "every variable is a scalar",
        ] {
            assert!(
                logged
                    .iter()
                    .any(|(s, m)| *s == ERROR && m.contains(needle)),
                "{needle}: {logged:?}"
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
