#!/usr/bin/env python3
"""Tests of the Python side of the surfvib wire contract.

Run with `python3 -m pytest controller/python` or plain
`python3 controller/python/test_contract.py` (stdlib unittest; pytest collects
the same cases).

- Layout: sizes, alignments, type names and field offsets of the ctypes
  payloads equal the Rust `#[repr(C)]` layout of shared/src/wire.rs (offsets
  hard-coded here from wire.rs; `tests/python_controller.rs` compares them with
  the Rust compiler's `offset_of!` as well).
- Control logic: which samples get answered (lockstep and free-running) and
  the soft-start / back-off law.
- Binding: each payload makes a round trip through real iceoryx2 shared memory
  from Python to Python, under a per-instance prefix (needs the iceoryx2
  package; fails with the install hint when it is missing).
"""

from __future__ import annotations

import ctypes
import math
import os
import sys
import time
import unittest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import surfvib_controller as sc  # noqa: E402

# (field, offset, size) in declaration order, from shared/src/wire.rs:
# u32 fields are 4 bytes, u64/f64 8, [f64; 3] 24; no padding anywhere since the
# two u32 fields come first and fill one 8-byte slot.
EXPECTED = {
    "PlantSample": (
        "surfvib_PlantSample_v2",
        192,
        [
            ("protocol_version", 0, 4),
            ("flags", 4, 4),
            ("tick", 8, 8),
            ("sim_time_s", 16, 8),
            ("send_time_ns", 24, 8),
            ("hook_load_n", 32, 8),
            ("surface_accel_m_s2", 40, 8),
            ("surface_rms_m_s2", 48, 8),
            ("wob_n", 56, 8),
            ("wob_age_s", 64, 8),
            ("downhole_rms_m_s2", 72, 8),
            ("downhole_rms_age_s", 80, 8),
            ("applied_amplitude_n", 88, 8),
            ("applied_frequency_hz", 96, 8),
            ("applied_phase_rad", 104, 8),
            ("last_command_seq", 112, 8),
            ("rejected_commands", 120, 8),
            ("stroke_used_m", 128, 8),
            ("stroke_peak_m", 136, 8),
            ("vibrator_limits", 144, 4),
            ("reserved", 148, 4),
            ("envelope_stroke_m", 152, 8),
            ("envelope_max_speed_m_s", 160, 8),
            ("envelope_max_force_n", 168, 8),
            ("envelope_max_power_w", 176, 8),
            ("top_impedance_n_s_m", 184, 8),
        ],
    ),
    "Command": (
        "surfvib_Command_v1",
        56,
        [
            ("protocol_version", 0, 4),
            ("enable", 4, 4),
            ("seq", 8, 8),
            ("answers_tick", 16, 8),
            ("amplitude_n", 24, 8),
            ("frequency_hz", 32, 8),
            ("send_time_ns", 40, 8),
            ("sample_send_time_ns", 48, 8),
        ],
    ),
    "GroundTruth": (
        "surfvib_GroundTruth_v1",
        88,
        [
            ("protocol_version", 0, 4),
            ("grade", 4, 4),
            ("tick", 8, 8),
            ("sim_time_s", 16, 8),
            ("wob_n", 24, 8),
            ("rop_m_s", 32, 8),
            ("bit_depth_m", 40, 8),
            ("rms_max_m_s2", 48, 8),
            ("rms_max_md_m", 56, 8),
            ("section_rms_max_m_s2", 64, 24),
        ],
    ),
    "PlantSettings": (
        "surfvib_PlantSettings_v1",
        224,
        [
            ("protocol_version", 0, 4),
            ("flags", 4, 4),
            ("revision", 8, 8),
            ("tick_s", 16, 8),
            ("control_period_s", 24, 8),
            ("control_period_ticks", 32, 8),
            ("ticks", 40, 8),
            ("duration_s", 48, 8),
            ("watchdog_s", 56, 8),
            ("lockstep_timeout_s", 64, 8),
            ("lockstep_give_up", 72, 8),
            ("max_amplitude_n", 80, 8),
            ("min_frequency_hz", 88, 8),
            ("max_frequency_hz", 96, 8),
            ("amplitude_rate_n_per_s", 104, 8),
            ("frequency_rate_hz_per_s", 112, 8),
            ("idle_frequency_hz", 120, 8),
            ("telemetry_mode", 128, 4),
            ("reserved", 132, 4),
            ("telemetry_refresh_s", 136, 8),
            ("telemetry_latency_s", 144, 8),
            ("telemetry_stale_after_s", 152, 8),
            ("wob_average_s", 160, 8),
            ("rms_window_s", 168, 8),
            ("gravity_m_s2", 176, 8),
            ("envelope_stroke_m", 184, 8),
            ("envelope_max_speed_m_s", 192, 8),
            ("envelope_max_force_n", 200, 8),
            ("envelope_max_power_w", 208, 8),
            ("top_impedance_n_s_m", 216, 8),
        ],
    ),
}


class LayoutTest(unittest.TestCase):
    def test_sizes_offsets_and_type_names_match_wire_rs(self):
        for payload in sc.PAYLOADS:
            with self.subTest(payload=payload.__name__):
                type_name, size, fields = EXPECTED[payload.__name__]
                self.assertEqual(payload.type_name(), type_name)
                self.assertEqual(ctypes.sizeof(payload), size)
                self.assertEqual(ctypes.alignment(payload), 8)
                got = [(f["name"], f["offset"], f["size"]) for f in sc.layout(payload)["fields"]]
                self.assertEqual(got, fields)

    def test_constants_match_wire_rs(self):
        self.assertEqual(sc.PROTOCOL_VERSION, 2)
        self.assertEqual(
            [
                sc.FLAG_WATCHDOG,
                sc.FLAG_WOB_VALID,
                sc.FLAG_DOWNHOLE_RMS_VALID,
                sc.FLAG_LOCKSTEP,
                sc.FLAG_FINAL,
                sc.FLAG_SATURATING,
                sc.FLAG_ENVELOPE,
            ],
            [1, 2, 4, 8, 16, 32, 64],
        )
        self.assertEqual(
            [sc.LIMIT_STROKE, sc.LIMIT_SPEED, sc.LIMIT_FORCE, sc.LIMIT_POWER, sc.LIMIT_OVERRUN],
            [1, 2, 4, 8, 16],
        )
        self.assertEqual([sc.TELEMETRY_IDEAL, sc.TELEMETRY_WIRED, sc.TELEMETRY_MUD_PULSE], [0, 1, 2])

    def test_the_envelope_caps_the_amplitude(self):
        s = sample(0)
        self.assertEqual(sc.envelope_cap_n(s, 1.0), math.inf)
        s.flags = sc.FLAG_ENVELOPE
        s.envelope_stroke_m = 0.03
        s.envelope_max_speed_m_s = 0.5
        s.envelope_max_force_n = 60e3
        s.envelope_max_power_w = 30e3
        s.top_impedance_n_s_m = 138e3
        self.assertAlmostEqual(sc.envelope_cap_n(s, 1.0), 138e3 * 2 * math.pi * 0.03)
        self.assertEqual(sc.envelope_cap_n(s, 10.0), 60e3)
        law = sc.SoftStartLaw(50e3, 1.0, 0.1, ramp_s=0.0)
        _, a, _ = law.update(s)
        self.assertAlmostEqual(a, 138e3 * 2 * math.pi * 0.03)

    def test_integer_fields_are_unsigned_and_floats_are_doubles(self):
        c = sc.Command(seq=2**64 - 1, amplitude_n=0.1)
        self.assertEqual(c.seq, 2**64 - 1)
        self.assertEqual(c.amplitude_n, 0.1)  # a double, not a float
        raw = bytes(c)
        self.assertEqual(raw[8:16], (2**64 - 1).to_bytes(8, "little"))

    def test_names_follow_ipc_rs(self):
        self.assertEqual(sc.iceoryx2_prefix("run-1"), "surfvib_run-1_")
        self.assertEqual(sc.service_name("run-1", sc.SERVICE_SAMPLES), "surfvib/run-1/plant/samples")
        self.assertEqual(sc.service_name("a", sc.SERVICE_COMMANDS), "surfvib/a/controller/commands")
        self.assertEqual(sc.service_name("a", sc.SERVICE_SAMPLE_EVENTS), "surfvib/a/plant/sample_events")
        self.assertEqual(sc.service_name("a", sc.SERVICE_GROUND_TRUTH), "surfvib/a/plant/ground_truth")
        self.assertEqual(sc.node_name("controller"), "surfvib-controller")
        self.assertEqual(sc.check_instance("run-1_A"), "run-1_A")
        for bad in ["", "a/b", "a b", "\u00fc", "x" * 41]:
            with self.assertRaisesRegex(ValueError, "not allowed"):
                sc.check_instance(bad)


def sample(tick, flags=0, rms=0.0, tick_s=1e-3):
    return sc.PlantSample(
        protocol_version=sc.PROTOCOL_VERSION,
        flags=flags,
        tick=tick,
        sim_time_s=tick * tick_s,
        surface_rms_m_s2=rms,
        send_time_ns=1000 + tick,
    )


class BoundaryTest(unittest.TestCase):
    def test_lockstep_answers_each_boundary_exactly_once(self):
        t = sc.BoundaryTracker(100)
        answered = [k for k in range(0, 1001) if t.should_answer(k, sc.FLAG_LOCKSTEP)]
        self.assertEqual(answered, list(range(0, 1001, 100)))
        # A boundary sample seen again (e.g. repeated) is not answered twice.
        self.assertFalse(t.should_answer(1000, sc.FLAG_LOCKSTEP))

    def test_lockstep_never_answers_off_boundary_even_after_a_gap(self):
        t = sc.BoundaryTracker(100)
        self.assertFalse(t.should_answer(150, sc.FLAG_LOCKSTEP))
        self.assertTrue(t.should_answer(200, sc.FLAG_LOCKSTEP))

    def test_free_running_answers_first_sample_of_each_period(self):
        t = sc.BoundaryTracker(100)
        ticks = [3, 50, 99, 101, 150, 260, 299, 300, 301, 1000]
        self.assertEqual([k for k in ticks if t.should_answer(k, 0)], [3, 101, 260, 300, 1000])

    def test_final_sample_is_not_answered(self):
        t = sc.BoundaryTracker(100)
        self.assertFalse(t.should_answer(500, sc.FLAG_LOCKSTEP | sc.FLAG_FINAL))


class LawTest(unittest.TestCase):
    def test_soft_start_ramps_to_the_target_over_the_ramp(self):
        law = sc.SoftStartLaw(20e3, 10.0, period_s=0.1, ramp_s=5.0)
        amps = []
        for k in range(0, 8001, 100):
            enable, amp, freq = law.update(sample(k))
            self.assertEqual(enable, 1)
            self.assertEqual(freq, 10.0)
            amps.append(amp)
        self.assertAlmostEqual(amps[0], 20e3 * 0.1 / 5.0)
        self.assertTrue(all(a <= b for a, b in zip(amps, amps[1:])), "monotonic ramp")
        self.assertAlmostEqual(amps[49], 20e3)  # t = 4.9 s (+ one period) -> full
        self.assertAlmostEqual(amps[-1], 20e3)

    def test_backs_off_above_the_rms_limit_and_recovers(self):
        law = sc.SoftStartLaw(20e3, 10.0, period_s=0.1, ramp_s=0.0)
        limit = 0.8 * sc.STANDARD_GRAVITY
        self.assertAlmostEqual(law.rms_limit_m_s2, 7.84532)
        _, a_ok, _ = law.update(sample(0, rms=limit * 0.5))
        self.assertEqual(a_ok, 20e3)
        _, a1, _ = law.update(sample(100, rms=limit * 1.1))
        _, a2, _ = law.update(sample(200, rms=limit * 1.1))
        self.assertLess(a1, a_ok)
        self.assertLess(a2, a1)
        for k in range(300, 30000, 100):
            _, a, _ = law.update(sample(k, rms=limit * 2))
        self.assertAlmostEqual(a, 20e3 * law.min_scale)  # floor, never off
        for k in range(30000, 60000, 100):
            _, a, _ = law.update(sample(k, rms=0.0))
        self.assertEqual(a, 20e3)
        self.assertTrue(all(math.isfinite(x) for x in (a, a1, a2)))

    def test_command_answers_the_sample(self):
        s = sample(300, flags=sc.FLAG_LOCKSTEP)
        before = time.monotonic_ns()
        c = sc.make_command(7, s, 1, 1234.5, 9.0)
        self.assertEqual(
            (c.protocol_version, c.enable, c.seq, c.answers_tick, c.amplitude_n, c.frequency_hz),
            (sc.PROTOCOL_VERSION, 1, 7, 300, 1234.5, 9.0),
        )
        self.assertEqual(c.sample_send_time_ns, s.send_time_ns)
        self.assertGreaterEqual(c.send_time_ns, before)


def remove_prefix_leftovers(instance):
    """iceoryx2 keeps one tiny *global_mgmt file per prefix in /dev/shm after
    its last node is gone; remove those of this test's own instances."""
    import glob  # noqa: PLC0415

    for path in glob.glob(f"/dev/shm/{sc.iceoryx2_prefix(instance)}*global_mgmt"):
        try:
            os.remove(path)
        except OSError:
            pass


def import_iceoryx2_or_fail(test):
    try:
        import iceoryx2  # noqa: F401, PLC0415
    except ImportError as e:
        test.fail(f"the iceoryx2 Python package is missing ({e}): {sc.REQUIREMENTS_HINT}")
    return iceoryx2


class BindingTest(unittest.TestCase):
    """Python publisher -> Python subscriber over real shared memory."""

    def test_payloads_round_trip_within_one_instance_only(self):
        iox = import_iceoryx2_or_fail(self)
        iox.set_log_level_from_env_or(iox.LogLevel.Warn)
        a, b = f"py{os.getpid()}a", f"py{os.getpid()}b"
        # Cleanups run after this method returned, so its nodes are dropped.
        self.addCleanup(remove_prefix_leftovers, a)
        self.addCleanup(remove_prefix_leftovers, b)
        node_a = sc.create_node(iox, sc.make_config(iox, a), "test")
        node_b = sc.create_node(iox, sc.make_config(iox, b), "test")
        ports = []
        try:
            sent = sample(42, flags=sc.FLAG_LOCKSTEP | sc.FLAG_WOB_VALID, rms=3.25)
            sent.hook_load_n = 182e3
            sent.rejected_commands = 2**63 + 5
            cmd = sc.make_command(1, sent, 1, 20e3, 10.0)
            truth = sc.GroundTruth(protocol_version=1, grade=3, tick=42, rop_m_s=4e-3)
            truth.section_rms_max_m_s2[:] = [1.5, 2.5, 3.5]
            for payload, value, suffix in (
                (sc.PlantSample, sent, sc.SERVICE_SAMPLES),
                (sc.Command, cmd, sc.SERVICE_COMMANDS),
                (sc.GroundTruth, truth, sc.SERVICE_GROUND_TRUTH),
            ):
                with self.subTest(payload=payload.__name__):
                    svc_a = (
                        node_a.service_builder(iox.ServiceName.new(sc.service_name(a, suffix)))
                        .publish_subscribe(payload)
                        .open_or_create()
                    )
                    svc_b = (
                        node_b.service_builder(iox.ServiceName.new(sc.service_name(b, suffix)))
                        .publish_subscribe(payload)
                        .open_or_create()
                    )
                    pub = svc_a.publisher_builder().create()
                    sub_a = svc_a.subscriber_builder().create()
                    sub_b = svc_b.subscriber_builder().create()
                    ports += [pub, sub_a, sub_b]
                    pub.send_copy(value)
                    got = sub_a.receive()
                    self.assertIsNotNone(got, "a sample arrives")
                    copy = sc.copy_payload(got, payload)
                    self.assertEqual(bytes(copy), bytes(value))
                    self.assertIsNone(sub_b.receive(), "instance b saw instance a's sample")

            # The controller's open() finds services that exist and reports
            # a layout mismatch as a contract error (exit 2).
            deadline = time.monotonic() + 1.0
            opened = sc.open_publish_subscribe(iox, node_a, a, sc.SERVICE_SAMPLES, sc.PlantSample, deadline)
            self.assertIsNotNone(opened)

            class OtherSample(ctypes.Structure):
                _fields_ = [("protocol_version", ctypes.c_uint32), ("flags", ctypes.c_uint32)]

                @staticmethod
                def type_name():
                    return "surfvib_PlantSample_v0"

            with self.assertRaises(sc.ControllerExit) as e:
                sc.open_publish_subscribe(iox, node_a, a, sc.SERVICE_SAMPLES, OtherSample, deadline)
            self.assertEqual(e.exception.code, sc.EXIT_CONTRACT)
            with self.assertRaises(sc.ControllerExit) as e:
                sc.open_publish_subscribe(
                    iox, node_a, a, "plant/absent", sc.PlantSample, time.monotonic() + 0.05
                )
            self.assertEqual(e.exception.code, sc.EXIT_TIMEOUT)
        finally:
            for p in ports:
                p.delete()


def plant_settings(period_ticks: int) -> "sc.PlantSettings":
    """What the plant publishes, at a 1 ms tick, with the default drive."""
    return sc.PlantSettings(
        protocol_version=sc.PROTOCOL_VERSION,
        revision=1,
        tick_s=1e-3,
        control_period_s=period_ticks * 1e-3,
        control_period_ticks=period_ticks,
        max_amplitude_n=50e3,
        min_frequency_hz=0.5,
        max_frequency_hz=40.0,
        amplitude_rate_n_per_s=10e3,
        frequency_rate_hz_per_s=5.0,
        gravity_m_s2=sc.STANDARD_GRAVITY,
    )


class ExitPathTest(unittest.TestCase):
    """The controller process's exit codes for what the real plant cannot be
    made to do on purpose (a foreign protocol version, going silent). A Python
    peer creates the run's services and publishes samples, as the plant does;
    the end-to-end run against the real plant is tests/python_controller.rs."""

    def run_controller_against(self, samples, *extra_args, wait_s=20.0, period_ticks=100):
        iox = import_iceoryx2_or_fail(self)
        import subprocess  # noqa: PLC0415

        instance = f"pyx{os.getpid()}x{time.monotonic_ns() & 0xFFFFFF:x}"
        self.addCleanup(remove_prefix_leftovers, instance)
        node = sc.create_node(iox, sc.make_config(iox, instance), "plant")
        svc = (
            node.service_builder(iox.ServiceName.new(sc.service_name(instance, sc.SERVICE_SAMPLES)))
            .publish_subscribe(sc.PlantSample)
            .create()
        )
        cmd_svc = (
            node.service_builder(iox.ServiceName.new(sc.service_name(instance, sc.SERVICE_COMMANDS)))
            .publish_subscribe(sc.Command)
            .create()
        )
        settings_svc = (
            node.service_builder(iox.ServiceName.new(sc.service_name(instance, sc.SERVICE_SETTINGS)))
            .publish_subscribe(sc.PlantSettings)
            .history_size(1)
            .create()
        )
        pub = svc.publisher_builder().create()
        sub = cmd_svc.subscriber_builder().create()
        settings_pub = settings_svc.publisher_builder().create()
        settings = plant_settings(period_ticks)
        commands = []
        proc = subprocess.Popen(
            [sys.executable, sc.__file__, "--instance", instance, "--wait", "poll", *extra_args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        try:
            until = time.monotonic() + wait_s
            # Like the plant: publish the settings (kept as history), then
            # start once the controller's publisher exists.
            settings_pub.send_copy(settings)
            while cmd_svc.dynamic_config.number_of_publishers == 0 and proc.poll() is None:
                self.assertLess(time.monotonic(), until, "the controller never connected")
                settings_pub.update_connections()
                time.sleep(0.01)
            # The controller reads the settings before its first answer.
            for _ in range(100):
                settings_pub.update_connections()
                time.sleep(0.001)
            for s in samples:
                pub.send_copy(s)
                # Like the plant in lockstep: wait at a boundary for the answer.
                boundary = (
                    s.flags & sc.FLAG_LOCKSTEP and not s.flags & sc.FLAG_FINAL and s.tick % period_ticks == 0
                )
                answer_by = time.monotonic() + 5.0
                while True:
                    while (c := sub.receive()) is not None:
                        commands.append(sc.copy_payload(c, sc.Command))
                    answered = any(c.answers_tick == s.tick for c in commands)
                    if not boundary or answered or time.monotonic() > answer_by or proc.poll() is not None:
                        break
                    time.sleep(0.0005)
            out, err = proc.communicate(timeout=max(0.1, until - time.monotonic()))
            while (c := sub.receive()) is not None:
                commands.append(sc.copy_payload(c, sc.Command))
            return proc.returncode, err, commands
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            pub.delete()
            sub.delete()
            settings_pub.delete()

    def test_lockstep_boundaries_answered_once_then_final_exits_0(self):
        ticks = list(range(0, 301))
        samples = [sample(k, flags=sc.FLAG_LOCKSTEP) for k in ticks]
        samples.append(sample(300, flags=sc.FLAG_LOCKSTEP | sc.FLAG_FINAL))
        code, err, commands = self.run_controller_against(samples)
        self.assertEqual(code, 0, err)
        self.assertIn("final sample at tick 300", err)
        self.assertEqual([c.answers_tick for c in commands], [0, 100, 200, 300])
        self.assertEqual([c.seq for c in commands], [1, 2, 3, 4])
        self.assertTrue(all(c.protocol_version == sc.PROTOCOL_VERSION and c.enable == 1 for c in commands))
        self.assertEqual([c.sample_send_time_ns for c in commands], [1000, 1100, 1200, 1300])

    def test_the_control_period_comes_from_the_plant(self):
        samples = [sample(k, flags=sc.FLAG_LOCKSTEP) for k in range(0, 151)]
        samples.append(sample(150, flags=sc.FLAG_LOCKSTEP | sc.FLAG_FINAL))
        code, err, commands = self.run_controller_against(samples, period_ticks=50)
        self.assertEqual(code, 0, err)
        self.assertIn("control period is 50 ms (50 ticks", err)
        self.assertEqual([c.answers_tick for c in commands], [0, 50, 100, 150])

    def test_a_period_flag_that_disagrees_with_the_plant_exits_2(self):
        code, err, commands = self.run_controller_against(
            [sample(0, flags=sc.FLAG_LOCKSTEP)], "--period-ms", "100", period_ticks=50
        )
        self.assertEqual(code, sc.EXIT_CONTRACT, err)
        self.assertIn("--period-ms 100 does not match the plant's 50 ms", err)
        self.assertEqual(commands, [])

    def test_the_target_is_kept_within_the_plant_limits(self):
        law = sc.SoftStartLaw(amplitude_n=45e3, frequency_hz=60.0, period_s=0.1, ramp_s=0.0)
        limits = plant_settings(100)
        limits.max_amplitude_n = 30e3
        law.within(limits)
        self.assertEqual((law.amplitude_n, law.frequency_hz), (30e3, 40.0))

    def test_protocol_mismatch_exits_2(self):
        bad = sample(0)
        bad.protocol_version = 3
        code, err, commands = self.run_controller_against([bad] * 3)
        self.assertEqual(code, sc.EXIT_CONTRACT, err)
        self.assertIn("protocol mismatch", err)
        self.assertIn("version 3", err)
        self.assertEqual(commands, [])

    def test_silence_after_the_first_sample_exits_3(self):
        code, err, _ = self.run_controller_against(
            [sample(0, flags=sc.FLAG_LOCKSTEP)], "--sample-timeout-s", "0.3"
        )
        self.assertEqual(code, sc.EXIT_TIMEOUT, err)
        self.assertIn("no sample for 0.3 s", err)


if __name__ == "__main__":
    unittest.main(verbosity=2)
