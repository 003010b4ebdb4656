#!/usr/bin/env python3
"""A surfvib controller in Python, speaking the plant's iceoryx2 contract.

It opens the services of one run (instance), reads the plant's samples, and at
every control boundary answers with a vibrator command: a fixed amplitude and
frequency, ramped up over the first seconds (soft start) and backed off while
the surface RMS acceleration is above a limit.

    python3 surfvib_controller.py --instance ID [--amplitude-kn 20]
        [--frequency-hz 10]

The control period, the tick and the drive limits come from the plant's
settings service (PlantSettings), read on connecting.

The payloads below mirror `shared/src/wire.rs` field by field; the service
names and the per-instance iceoryx2 prefix mirror `shared/src/ipc.rs`. Run
`python3 surfvib_controller.py --print-layout` to see the layout as JSON.

Exit codes: 0 the plant sent its final sample; 1 an unexpected iceoryx2
failure; 2 a bad argument, a missing iceoryx2 package, or a contract mismatch
(protocol version, payload type); 3 a time-out (the plant never came, or sent
nothing for --sample-timeout-s after the first sample); 130/143 stopped by
SIGINT/SIGTERM.
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import re
import signal
import sys
import time
from typing import Any, Optional

# ---------------------------------------------------------------------------
# The wire contract (shared/src/wire.rs). Keep in step with it: any change of
# a layout there bumps PROTOCOL_VERSION and the `_vN` of its type name.
# ---------------------------------------------------------------------------

#: Version of the payload layouts; every payload starts with it.
PROTOCOL_VERSION = 2

#: PlantSample.flags: the watchdog holds the vibrator in its safe state.
FLAG_WATCHDOG = 1 << 0
#: PlantSample.flags: wob_n holds a delivered value.
FLAG_WOB_VALID = 1 << 1
#: PlantSample.flags: downhole_rms_m_s2 holds a delivered value.
FLAG_DOWNHOLE_RMS_VALID = 1 << 2
#: PlantSample.flags: the plant runs in lockstep and waits for a command
#: answering this sample's tick.
FLAG_LOCKSTEP = 1 << 3
#: PlantSample.flags: this is the last sample of the run.
FLAG_FINAL = 1 << 4
#: PlantSample.flags: an envelope limit bound during this tick.
FLAG_SATURATING = 1 << 5
#: PlantSample.flags: the plant has a vibrator envelope; envelope_* hold it.
FLAG_ENVELOPE = 1 << 6

#: PlantSample.vibrator_limits: stroke, piston speed (flow), force, power
#: limits that bound during the tick; overrun: the piston went past its
#: stroke or speed because force or power could not hold it.
LIMIT_STROKE = 1 << 0
LIMIT_SPEED = 1 << 1
LIMIT_FORCE = 1 << 2
LIMIT_POWER = 1 << 3
LIMIT_OVERRUN = 1 << 4

#: Standard gravity, m/s^2 (shared/src/units.rs).
STANDARD_GRAVITY = 9.80665

#: PlantSettings.telemetry_mode: every tick, no delay; wired pipe; mud pulse.
TELEMETRY_IDEAL = 0
TELEMETRY_WIRED = 1
TELEMETRY_MUD_PULSE = 2


class PlantSample(ctypes.Structure):
    """What the rig's sensors show the controller (wire.rs `PlantSample`)."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("tick", ctypes.c_uint64),
        ("sim_time_s", ctypes.c_double),
        ("send_time_ns", ctypes.c_uint64),
        ("hook_load_n", ctypes.c_double),
        ("surface_accel_m_s2", ctypes.c_double),
        ("surface_rms_m_s2", ctypes.c_double),
        ("wob_n", ctypes.c_double),
        ("wob_age_s", ctypes.c_double),
        ("downhole_rms_m_s2", ctypes.c_double),
        ("downhole_rms_age_s", ctypes.c_double),
        ("applied_amplitude_n", ctypes.c_double),
        ("applied_frequency_hz", ctypes.c_double),
        ("applied_phase_rad", ctypes.c_double),
        ("last_command_seq", ctypes.c_uint64),
        ("rejected_commands", ctypes.c_uint64),
        ("stroke_used_m", ctypes.c_double),
        ("stroke_peak_m", ctypes.c_double),
        ("vibrator_limits", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("envelope_stroke_m", ctypes.c_double),
        ("envelope_max_speed_m_s", ctypes.c_double),
        ("envelope_max_force_n", ctypes.c_double),
        ("envelope_max_power_w", ctypes.c_double),
        ("top_impedance_n_s_m", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust `#[type_name]`: iceoryx2 matches services on it."""
        return "surfvib_PlantSample_v2"


class Command(ctypes.Structure):
    """A controller's answer: the vibrator setting it wants (wire.rs `Command`)."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("enable", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("answers_tick", ctypes.c_uint64),
        ("amplitude_n", ctypes.c_double),
        ("frequency_hz", ctypes.c_double),
        ("send_time_ns", ctypes.c_uint64),
        ("sample_send_time_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust `#[type_name]`: iceoryx2 matches services on it."""
        return "surfvib_Command_v1"


class GroundTruth(ctypes.Structure):
    """What really happens along the string, for scoring only (wire.rs
    `GroundTruth`). This controller does not use it."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("grade", ctypes.c_uint32),
        ("tick", ctypes.c_uint64),
        ("sim_time_s", ctypes.c_double),
        ("wob_n", ctypes.c_double),
        ("rop_m_s", ctypes.c_double),
        ("bit_depth_m", ctypes.c_double),
        ("rms_max_m_s2", ctypes.c_double),
        ("rms_max_md_m", ctypes.c_double),
        ("section_rms_max_m_s2", ctypes.c_double * 3),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust `#[type_name]`: iceoryx2 matches services on it."""
        return "surfvib_GroundTruth_v1"


class PlantSettings(ctypes.Structure):
    """How the plant runs (wire.rs `PlantSettings`): published before tick 0
    and kept as history, so a controller reads it on connecting instead of
    repeating the plant's flags. docs/controller-contract.md has every field."""

    _fields_ = [
        ("protocol_version", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("revision", ctypes.c_uint64),
        ("tick_s", ctypes.c_double),
        ("control_period_s", ctypes.c_double),
        ("control_period_ticks", ctypes.c_uint64),
        ("ticks", ctypes.c_uint64),
        ("duration_s", ctypes.c_double),
        ("watchdog_s", ctypes.c_double),
        ("lockstep_timeout_s", ctypes.c_double),
        ("lockstep_give_up", ctypes.c_uint64),
        ("max_amplitude_n", ctypes.c_double),
        ("min_frequency_hz", ctypes.c_double),
        ("max_frequency_hz", ctypes.c_double),
        ("amplitude_rate_n_per_s", ctypes.c_double),
        ("frequency_rate_hz_per_s", ctypes.c_double),
        ("idle_frequency_hz", ctypes.c_double),
        ("telemetry_mode", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("telemetry_refresh_s", ctypes.c_double),
        ("telemetry_latency_s", ctypes.c_double),
        ("telemetry_stale_after_s", ctypes.c_double),
        ("wob_average_s", ctypes.c_double),
        ("rms_window_s", ctypes.c_double),
        ("gravity_m_s2", ctypes.c_double),
        ("envelope_stroke_m", ctypes.c_double),
        ("envelope_max_speed_m_s", ctypes.c_double),
        ("envelope_max_force_n", ctypes.c_double),
        ("envelope_max_power_w", ctypes.c_double),
        ("top_impedance_n_s_m", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust `#[type_name]`: iceoryx2 matches services on it."""
        return "surfvib_PlantSettings_v1"


PAYLOADS = (PlantSample, Command, GroundTruth, PlantSettings)


def layout(payload: type) -> dict:
    """Size, alignment, type name and field offsets of a payload type."""
    return {
        "type_name": payload.type_name(),
        "size": ctypes.sizeof(payload),
        "align": ctypes.alignment(payload),
        "fields": [
            {
                "name": name,
                "offset": getattr(payload, name).offset,
                "size": getattr(payload, name).size,
            }
            for name, _ in payload._fields_
        ],
    }


def envelope_cap_n(sample: PlantSample, frequency_hz: float) -> float:
    """The largest amplitude the plant's envelope allows at `frequency_hz`, N
    (infinite without an envelope): min(F_max, Z omega X_max, Z v_max,
    sqrt(P_max Z)), as `Envelope::max_amplitude_n` in
    controller/src/law/actuator.rs. A term whose numbers are not finite and
    positive does not cap."""
    if not sample.flags & FLAG_ENVELOPE:
        return math.inf

    def ok(x: float) -> bool:
        return math.isfinite(x) and x > 0.0

    z = sample.top_impedance_n_s_m
    cap = math.inf
    if ok(sample.envelope_max_force_n):
        cap = min(cap, sample.envelope_max_force_n)
    if ok(z):
        if ok(sample.envelope_stroke_m) and ok(frequency_hz):
            cap = min(cap, z * 2.0 * math.pi * frequency_hz * sample.envelope_stroke_m)
        if ok(sample.envelope_max_speed_m_s):
            cap = min(cap, z * sample.envelope_max_speed_m_s)
        if ok(sample.envelope_max_power_w):
            cap = min(cap, math.sqrt(sample.envelope_max_power_w * z))
    return cap


def contract() -> dict:
    """The whole wire contract as data (what --print-layout prints)."""
    return {
        "protocol_version": PROTOCOL_VERSION,
        "flags": {
            name: value
            for name, value in globals().items()
            if name.startswith("FLAG_") and isinstance(value, int)
        },
        "limits": {
            name: value
            for name, value in globals().items()
            if name.startswith("LIMIT_") and isinstance(value, int)
        },
        "telemetry_modes": {
            name: value
            for name, value in globals().items()
            if name.startswith("TELEMETRY_") and isinstance(value, int)
        },
        "payloads": [layout(t) for t in PAYLOADS],
    }


# ---------------------------------------------------------------------------
# Per-run isolation (shared/src/ipc.rs)
# ---------------------------------------------------------------------------

#: Longest instance id accepted (it becomes part of file names).
MAX_INSTANCE_LEN = 40
_INSTANCE_RE = re.compile(r"^[A-Za-z0-9_-]{1,%d}$" % MAX_INSTANCE_LEN)

SERVICE_SAMPLES = "plant/samples"
SERVICE_SAMPLE_EVENTS = "plant/sample_events"
SERVICE_COMMANDS = "controller/commands"
SERVICE_GROUND_TRUTH = "plant/ground_truth"
SERVICE_SETTINGS = "plant/settings"


def check_instance(instance: str) -> str:
    """Returns the id, or raises ValueError with the rule ipc.rs applies."""
    if not _INSTANCE_RE.match(instance):
        raise ValueError(
            f"instance id {instance!r} is not allowed: use 1 to "
            f"{MAX_INSTANCE_LEN} characters from A-Z a-z 0-9 _ -"
        )
    return instance


# iceoryx2's root path for its static files (shared/src/ipc.rs ROOT_DIR):
# on a tmpfs, so opening services does not wait for fsyncs to a disk.
ICEORYX2_ROOT_PATH = "/dev/shm/surfvib-iceoryx2/"


def iceoryx2_prefix(instance: str) -> str:
    """The iceoryx2 `global.prefix` of a run."""
    return f"surfvib_{instance}_"


def service_name(instance: str, suffix: str) -> str:
    """Name of one of the run's services, e.g. surfvib/ID/plant/samples."""
    return f"surfvib/{instance}/{suffix}"


def node_name(role: str) -> str:
    """Node names are surfvib-<role>."""
    return f"surfvib-{role}"


# ---------------------------------------------------------------------------
# Control: when to answer, and what (pure, no I/O: unit-testable)
# ---------------------------------------------------------------------------


class BoundaryTracker:
    """Decides which samples get a command.

    Lockstep (FLAG_LOCKSTEP): the plant waits at ticks that are multiples of the
    control period, so exactly those samples are answered, each once.
    Free-running: the first sample seen in each new control period is answered
    (samples may be dropped when the controller is slow; the boundary sample
    itself may be one of them).
    """

    def __init__(self, period_ticks: int):
        if period_ticks < 1:
            raise ValueError("the control period must be at least one tick")
        self.period_ticks = period_ticks
        self._last_tick: Optional[int] = None
        self._last_period: Optional[int] = None

    def should_answer(self, tick: int, flags: int) -> bool:
        if flags & FLAG_FINAL:
            return False  # the run is over: nothing applies a command any more
        if self._last_tick is not None and tick <= self._last_tick:
            return False  # already answered (or an older sample)
        if flags & FLAG_LOCKSTEP:
            answer = tick % self.period_ticks == 0
        else:
            answer = (
                self._last_period is None
                or tick // self.period_ticks > self._last_period
            )
        if answer:
            self._last_tick = tick
            self._last_period = tick // self.period_ticks
        return answer


class SoftStartLaw:
    """Fixed amplitude and frequency with a soft start and an RMS back-off.

    amplitude = target * ramp * scale, where ramp rises linearly from one
    control period's worth to 1 over `ramp_s` of plant time after the first
    sample (so even the first command vibrates gently), and scale drops by
    `backoff` (down to `min_scale`) at each command while the surface running
    RMS acceleration is above `rms_limit_m_s2`, and recovers by `recover` per
    command once it is below again.
    """

    def __init__(
        self,
        amplitude_n: float,
        frequency_hz: float,
        period_s: float,
        ramp_s: float = 5.0,
        rms_limit_m_s2: float = 0.8 * STANDARD_GRAVITY,
        backoff: float = 0.7,
        recover: float = 0.05,
        min_scale: float = 0.1,
    ):
        self.amplitude_n = amplitude_n
        self.frequency_hz = frequency_hz
        self.period_s = period_s
        self.ramp_s = ramp_s
        self.rms_limit_m_s2 = rms_limit_m_s2
        self.backoff = backoff
        self.recover = recover
        self.min_scale = min_scale
        self.scale = 1.0
        self.t0: Optional[float] = None
        self.backed_off = 0  # commands issued while over the limit

    def start(self, sim_time_s: float) -> None:
        """Marks the start of the soft-start ramp (the first sample seen)."""
        if self.t0 is None:
            self.t0 = sim_time_s

    def within(self, settings: PlantSettings) -> None:
        """Keeps the target within the plant's published drive limits (a
        command beyond them would be refused and counted)."""
        self.amplitude_n = min(self.amplitude_n, settings.max_amplitude_n)
        self.frequency_hz = min(max(self.frequency_hz, settings.min_frequency_hz), settings.max_frequency_hz)

    def update(self, sample: PlantSample) -> tuple[int, float, float]:
        """Returns (enable, amplitude_n, frequency_hz) answering `sample`."""
        self.start(sample.sim_time_s)
        assert self.t0 is not None
        if self.ramp_s > 0.0:
            elapsed = sample.sim_time_s - self.t0 + self.period_s
            ramp = min(1.0, max(0.0, elapsed / self.ramp_s))
        else:
            ramp = 1.0
        if sample.surface_rms_m_s2 > self.rms_limit_m_s2:
            self.scale = max(self.min_scale, self.scale * self.backoff)
            self.backed_off += 1
        else:
            self.scale = min(1.0, self.scale + self.recover)
        amplitude = min(self.amplitude_n * ramp * self.scale, envelope_cap_n(sample, self.frequency_hz))
        return 1, amplitude, self.frequency_hz


def make_command(
    seq: int, sample: PlantSample, enable: int, amplitude_n: float, frequency_hz: float
) -> Command:
    """The Command answering `sample` (send_time_ns is stamped here)."""
    return Command(
        protocol_version=PROTOCOL_VERSION,
        enable=enable,
        seq=seq,
        answers_tick=sample.tick,
        amplitude_n=amplitude_n,
        frequency_hz=frequency_hz,
        send_time_ns=time.monotonic_ns(),
        sample_send_time_ns=sample.send_time_ns,
    )


# ---------------------------------------------------------------------------
# iceoryx2
# ---------------------------------------------------------------------------

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_CONTRACT = 2
EXIT_TIMEOUT = 3

REQUIREMENTS_HINT = "pip install -r controller/python/requirements.txt"


class ControllerExit(Exception):
    """Ends the run with an exit code and a message for stderr."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


def import_iceoryx2() -> Any:
    try:
        import iceoryx2  # noqa: PLC0415 (imported late so the layout works without it)
    except ImportError as e:
        raise ControllerExit(
            EXIT_CONTRACT,
            f"the iceoryx2 Python package is missing ({e}): {REQUIREMENTS_HINT}",
        ) from e
    return iceoryx2


def make_config(iox: Any, instance: str) -> Any:
    """The run's iceoryx2 config: defaults, with surfvib's root path and
    the per-instance prefix."""
    config = iox.config.default()
    config.global_cfg.root_path = iox.Path.new(ICEORYX2_ROOT_PATH)
    config.global_cfg.prefix = iox.FileName.new(iceoryx2_prefix(instance))
    return config


def remove_stale_nodes(iox: Any, config: Any) -> int:
    """Removes what dead nodes of this instance left behind (as ipc.rs does)."""
    cleaned = 0
    try:
        states = iox.Node.list(iox.ServiceType.Ipc, config)
    except Exception:  # noqa: BLE001 (clean-up is best effort)
        return 0
    for state in states:
        if isinstance(state, iox.NodeState.Dead):
            try:
                state[0].try_remove_stale_resources()
                cleaned += 1
            except Exception:  # noqa: BLE001
                pass
    return cleaned


def create_node(iox: Any, config: Any, role: str) -> Any:
    remove_stale_nodes(iox, config)
    return (
        iox.NodeBuilder.new()
        .name(iox.NodeName.new(node_name(role)))
        .config(config)
        # Python handles SIGINT/SIGTERM itself (see main()).
        .signal_handling_mode(iox.SignalHandlingMode.Disabled)
        .create(iox.ServiceType.Ipc)
    )


def _error_name(e: Exception) -> str:
    return e.args[0] if e.args and isinstance(e.args[0], str) else repr(e)


#: Open failures that mean "not there yet": wait and try again.
RETRY_OPEN_ERRORS = ("DoesNotExist", "HangsInCreation", "IsMarkedForDestruction", "ServiceInCorruptedState")
#: Open failures that mean the plant speaks another contract.
CONTRACT_OPEN_ERRORS = ("IncompatibleTypes", "IncompatibleMessagingPattern", "VersionMismatch")


def open_publish_subscribe(
    iox: Any, node: Any, instance: str, suffix: str, payload: type, deadline: float
) -> Any:
    """Opens a service the plant creates, waiting for it until `deadline`
    (time.monotonic()). The controller never creates the plant's services, so
    the plant's own settings always apply."""
    name = iox.ServiceName.new(service_name(instance, suffix))
    while True:
        try:
            return node.service_builder(name).publish_subscribe(payload).open()
        except iox.PublishSubscribeOpenError as e:
            reason = _error_name(e)
            if reason in CONTRACT_OPEN_ERRORS:
                raise ControllerExit(
                    EXIT_CONTRACT,
                    f"service {service_name(instance, suffix)} does not match this controller "
                    f"({reason}; expected payload {payload.type_name()}, {ctypes.sizeof(payload)} "
                    "bytes): the plant was built against another wire layout or iceoryx2 version",
                ) from e
            if reason not in RETRY_OPEN_ERRORS:
                raise ControllerExit(
                    EXIT_FAILURE,
                    f"cannot open service {service_name(instance, suffix)}: {reason}",
                ) from e
        if time.monotonic() >= deadline:
            raise ControllerExit(
                EXIT_TIMEOUT,
                f"no plant: service {service_name(instance, suffix)} does not exist "
                f"(is `surfvib-plant --instance {instance}` running?)",
            )
        time.sleep(0.02)


def open_event(iox: Any, node: Any, instance: str, suffix: str) -> Any:
    """Opens an event service if it exists, else returns None."""
    name = iox.ServiceName.new(service_name(instance, suffix))
    try:
        return node.service_builder(name).event().open()
    except Exception:  # noqa: BLE001 (optional: the controller polls without it)
        return None


def copy_payload(sample: Any, payload: type) -> Any:
    """Copies a received payload out of shared memory and releases the sample."""
    value = payload()
    ctypes.memmove(ctypes.byref(value), sample.payload_ptr, ctypes.sizeof(payload))
    sample.delete()
    return value


def wait_for_settings(subscriber: Any, instance: str, deadline: float) -> PlantSettings:
    """The newest PlantSettings the plant published (it hands them to a new
    subscriber while it waits for a controller and at every control
    boundary); exit 3 if none came by `deadline`, 2 for another protocol."""
    newest = None
    while True:
        while (got := subscriber.receive()) is not None:
            newest = copy_payload(got, PlantSettings)
        if newest is not None:
            if newest.protocol_version != PROTOCOL_VERSION:
                raise ControllerExit(
                    EXIT_CONTRACT,
                    f"protocol mismatch: the plant's settings are protocol version "
                    f"{newest.protocol_version}, this controller speaks {PROTOCOL_VERSION}",
                )
            return newest
        if time.monotonic() >= deadline:
            raise ControllerExit(
                EXIT_TIMEOUT,
                f"the plant published no settings on {service_name(instance, SERVICE_SETTINGS)} "
                "before the connect time-out",
            )
        time.sleep(0.001)


def check_settings(args: argparse.Namespace, settings: PlantSettings) -> None:
    """--period-ms and --tick-ms are optional; given, they must be the plant's."""
    for flag, mine, plants in (
        ("--period-ms", args.period_ms, settings.control_period_s * 1e3),
        ("--tick-ms", args.tick_ms, settings.tick_s * 1e3),
    ):
        if mine is not None and abs(mine - plants) > 1e-6 * max(1.0, plants):
            raise ControllerExit(
                EXIT_CONTRACT,
                f"{flag} {mine:g} does not match the plant's {plants:g} ms; leave {flag} out "
                "to use the plant's",
            )


class Stats:
    def __init__(self) -> None:
        self.samples = 0
        self.commands = 0
        self.first_tick: Optional[int] = None
        self.last_tick: Optional[int] = None
        self.lockstep = False


def log(message: str) -> None:
    print(f"surfvib_controller: {message}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    """Connects, controls, and returns the exit code (raises ControllerExit)."""
    iox = import_iceoryx2()
    iox.set_log_level_from_env_or(iox.LogLevel.Warn)
    instance = args.instance
    config = make_config(iox, instance)
    node = create_node(iox, config, args.role)

    deadline = time.monotonic() + args.connect_timeout_s
    samples = open_publish_subscribe(iox, node, instance, SERVICE_SAMPLES, PlantSample, deadline)
    commands = open_publish_subscribe(iox, node, instance, SERVICE_COMMANDS, Command, deadline)
    # The plant creates its settings service last: once it is there, the
    # plant is ready.
    settings_svc = open_publish_subscribe(iox, node, instance, SERVICE_SETTINGS, PlantSettings, deadline)
    events = open_event(iox, node, instance, SERVICE_SAMPLE_EVENTS) if args.wait == "event" else None

    # Subscriber (and listener) before the publisher: the plant starts its
    # clock once a command publisher exists, and a subscriber only receives
    # what is sent after it connected.
    subscriber = samples.subscriber_builder().create()
    settings_sub = settings_svc.subscriber_builder().create()
    listener = events.listener_builder().create() if events is not None else None
    try:
        settings = wait_for_settings(settings_sub, instance, deadline)
        check_settings(args, settings)
    except BaseException:
        subscriber.delete()
        settings_sub.delete()
        if listener is not None:
            listener.delete()
        raise
    # Only a controller that agrees with the plant's settings makes a command
    # publisher: the plant starts its clock for the first one.
    publisher = commands.publisher_builder().create()
    period_ticks = settings.control_period_ticks
    wait_how = "events" if listener is not None else f"polling every {args.poll_us} us"
    law = SoftStartLaw(
        amplitude_n=args.amplitude_kn * 1e3,
        frequency_hz=args.frequency_hz,
        period_s=settings.control_period_s,
        ramp_s=args.ramp_s,
        rms_limit_m_s2=args.rms_limit_g * STANDARD_GRAVITY,
    )
    law.within(settings)
    log(
        f"instance {instance}: connected ({wait_how}); the plant's control period is "
        f"{settings.control_period_s * 1e3:g} ms ({period_ticks} ticks of {settings.tick_s * 1e3:g} ms); "
        f"answering with {law.amplitude_n / 1e3:g} kN at {law.frequency_hz:g} Hz"
    )
    tracker = BoundaryTracker(period_ticks)
    stats = Stats()
    seq = 0
    wait_timeout = iox.Duration.from_millis(args.event_wait_ms) if listener is not None else None
    poll_s = args.poll_us * 1e-6
    last_sample_at = time.monotonic()

    try:
        while True:
            got_any = False
            while True:
                received = subscriber.receive()
                if received is None:
                    break
                sample = copy_payload(received, PlantSample)
                got_any = True
                stats.samples += 1
                if sample.protocol_version != PROTOCOL_VERSION:
                    raise ControllerExit(
                        EXIT_CONTRACT,
                        f"protocol mismatch: the plant speaks protocol version "
                        f"{sample.protocol_version}, this controller speaks {PROTOCOL_VERSION}",
                    )
                if stats.first_tick is None:
                    stats.first_tick = sample.tick
                    law.start(sample.sim_time_s)
                stats.last_tick = sample.tick
                stats.lockstep = bool(sample.flags & FLAG_LOCKSTEP)
                if tracker.should_answer(sample.tick, sample.flags):
                    enable, amplitude_n, frequency_hz = law.update(sample)
                    seq += 1
                    publisher.send_copy(make_command(seq, sample, enable, amplitude_n, frequency_hz))
                    stats.commands += 1
                    if args.verbose:
                        log(
                            f"tick {sample.tick}: seq {seq}, {amplitude_n / 1e3:.2f} kN at "
                            f"{frequency_hz:g} Hz (surface RMS {sample.surface_rms_m_s2:.2f} m/s^2)"
                        )
                if sample.flags & FLAG_FINAL:
                    log(
                        f"final sample at tick {sample.tick}: {stats.samples} samples, "
                        f"{stats.commands} commands sent, lockstep {stats.lockstep}, "
                        f"{law.backed_off} backed off, plant saw {sample.rejected_commands} rejected"
                    )
                    return EXIT_OK
            now = time.monotonic()
            if got_any:
                last_sample_at = now
            elif stats.first_tick is None:
                if now >= deadline + args.sample_timeout_s:
                    raise ControllerExit(
                        EXIT_TIMEOUT,
                        f"the plant's services exist but no sample came within "
                        f"{args.connect_timeout_s + args.sample_timeout_s:g} s of the start",
                    )
            elif now - last_sample_at >= args.sample_timeout_s:
                raise ControllerExit(
                    EXIT_TIMEOUT,
                    f"no sample for {args.sample_timeout_s:g} s after tick {stats.last_tick} "
                    f"({stats.samples} samples, {stats.commands} commands): the plant is gone",
                )
            if listener is not None:
                # Wakes on the plant's notify (each sample in real time, each
                # control boundary and the final sample in lockstep; the loop
                # above reads every queued sample); the time-out only bounds
                # the wait, so a plant that never notifies still works.
                listener.timed_wait(wait_timeout)
            else:
                time.sleep(poll_s)
    finally:
        # Release the ports and the node now, not at interpreter exit (when
        # iceoryx2 objects may never be dropped and stay behind as stale).
        publisher.delete()
        subscriber.delete()
        settings_sub.delete()
        if listener is not None:
            listener.delete()
        del publisher, subscriber, settings_sub, listener, samples, commands, settings_svc, events, node


def parse_args(argv: Optional[list[str]]) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="surfvib_controller.py",
        description="A surfvib controller over iceoryx2: soft-start fixed setting with RMS back-off.",
    )
    p.add_argument("--instance", help="the run's instance id (printed by the launcher)")
    p.add_argument("--amplitude-kn", type=float, default=20.0, help="force amplitude, kN (default 20)")
    p.add_argument("--frequency-hz", type=float, default=10.0, help="frequency, Hz (default 10)")
    p.add_argument(
        "--period-ms", type=float, default=None,
        help="control period, ms (default: the plant's, from its settings; given, it must match)",
    )
    p.add_argument(
        "--tick-ms", type=float, default=None,
        help="the plant's tick, ms (default: from the plant's settings; given, it must match)",
    )
    p.add_argument("--ramp-s", type=float, default=5.0, help="soft-start ramp, s of plant time (default 5)")
    p.add_argument(
        "--rms-limit-g", type=float, default=0.8,
        help="back off while the surface RMS acceleration is above this, g (default 0.8)",
    )
    p.add_argument(
        "--connect-timeout-s", type=float, default=30.0,
        help="how long to wait for the plant's services (default 30)",
    )
    p.add_argument(
        "--sample-timeout-s", type=float, default=5.0,
        help="exit 3 when no sample comes for this long (default 5)",
    )
    p.add_argument(
        "--wait", choices=("event", "poll"), default="event",
        help="wake on the plant's sample events (default; polls if the service is absent) or poll",
    )
    p.add_argument("--poll-us", type=int, default=200, help="poll interval, us (default 200)")
    p.add_argument(
        "--event-wait-ms", type=int, default=2,
        help="longest wait for one sample event, ms (default 2)",
    )
    p.add_argument("--role", default="controller", help="node role: node name surfvib-<role>")
    p.add_argument("--verbose", action="store_true", help="log every command")
    p.add_argument("--print-layout", action="store_true", help="print the payload layouts as JSON and exit")
    args = p.parse_args(argv)
    if args.print_layout:
        return args
    if args.instance is None:
        p.error("--instance is required")
    try:
        check_instance(args.instance)
    except ValueError as e:
        p.error(str(e))
    for flag, value in (("--period-ms", args.period_ms), ("--tick-ms", args.tick_ms)):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            p.error(f"{flag} {value:g} is not allowed: it must be a positive number of ms")
    if not (args.amplitude_kn >= 0.0) or not (args.frequency_hz > 0.0):
        p.error("--amplitude-kn must be >= 0 and --frequency-hz > 0")
    if args.poll_us < 1 or args.event_wait_ms < 1:
        p.error("--poll-us and --event-wait-ms must be >= 1")
    return args


def main(argv: Optional[list[str]] = None) -> int:
    args = parse_args(argv)
    if args.print_layout:
        print(json.dumps(contract(), indent=2))
        return EXIT_OK

    def on_signal(signum: int, _frame: Any) -> None:
        # Runs between two Python statements (never inside an iceoryx2 call);
        # unwinding through run()'s `finally` releases the ports.
        raise ControllerExit(128 + signum, f"stopped by signal {signal.Signals(signum).name}")

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        return run(args)
    except ControllerExit as e:
        log(e.message)
        return e.code
    except Exception as e:  # noqa: BLE001 (an iceoryx2 call failed: say which, exit 1)
        log(f"failed: {type(e).__name__}: {e}")
        return EXIT_FAILURE


if __name__ == "__main__":
    sys.exit(main())
