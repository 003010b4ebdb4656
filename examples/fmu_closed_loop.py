#!/usr/bin/env python3
"""Close a control loop around the surfvib FMU with FMPy.

    surfvib fmu configs/paper.toml --out surfvib.fmu
    python3 examples/fmu_closed_loop.py surfvib.fmu --duration 60

The FMU is the plant (FMI 3.0 co-simulation, `surfvib fmu`); this script is
the co-simulation master and the controller. Every communication step
(--step, default 10 ms, a whole number of the FMU's solver steps) it reads
the outputs, and once per control period (--period, default 1 s) it moves
the vibrator's force amplitude: up while the largest running RMS along the
string stays below the target grade's band, down when it reaches it. That
is a plain hill climb on WOB under an RMS ceiling, the same job as surfvib's
built-in controller, here written by a user against the FMU only.

It prints one line per control period and a summary; --csv FILE writes
every communication step. Needs `pip install fmpy`.
"""

import argparse
import csv
import sys

from fmpy import read_model_description, extract
from fmpy.fmi3 import FMU3Slave
from fmpy.fmi1 import FMICallException


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("fmu", help="the FMU that `surfvib fmu` wrote")
    p.add_argument("--duration", type=float, default=60.0, help="simulated time, s")
    p.add_argument("--step", type=float, default=0.01, help="communication step, s")
    p.add_argument("--period", type=float, default=1.0, help="control period, s")
    p.add_argument("--frequency", type=float, default=10.0, help="vibrator frequency, Hz")
    p.add_argument("--start-amplitude", type=float, default=5.0, help="first amplitude, kN")
    p.add_argument("--amplitude-step", type=float, default=2.5, help="amplitude change per period, kN")
    p.add_argument("--max-grade", type=int, default=2, help="largest grade allowed (0..7)")
    p.add_argument("--csv", help="write every communication step here")
    args = p.parse_args()

    md = read_model_description(args.fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unit = {v.name: v.unit for v in md.modelVariables}
    # The FMU declares the config's vibrator limits as the inputs' max.
    amplitude_max = float(next(v for v in md.modelVariables if v.name == "amplitude").max)
    unzipped = extract(args.fmu)
    fmu = FMU3Slave(
        guid=md.guid,
        unzipDirectory=unzipped,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="closed_loop",
    )
    refused = []

    def log(env, status, category, message):
        # The FMU explains every refusal here (fmi3Error follows).
        refused.append(message.decode())
        print(f"FMU: {message.decode()}", file=sys.stderr)

    fmu.instantiate(logMessage=log)
    fmu.enterInitializationMode(startTime=0.0)
    amplitude = args.start_amplitude
    fmu.setBoolean([vr["enable"]], [True])
    fmu.setFloat64([vr["amplitude"], vr["frequency"]], [amplitude, args.frequency])
    fmu.exitInitializationMode()

    outputs = ["wob", "hook_load", "surface_rms", "rms_max", "rop", "bit_depth"]
    out_vrs = [vr[n] for n in outputs]
    rows = []
    t = 0.0
    steps = round(args.duration / args.step)
    per_period = max(1, round(args.period / args.step))
    wob_sum = {}
    print(
        f"{'t (s)':>7} {'amplitude (kN)':>15} {'WOB (kN)':>9} "
        f"{'rms_max (m/s2)':>15} {'grade':>5}"
    )
    for k in range(1, steps + 1):
        try:
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=args.step)
        except FMICallException as e:
            print(f"doStep at t = {t} s failed ({e}): {refused[-1] if refused else ''}")
            return 1
        t = k * args.step
        values = dict(zip(outputs, fmu.getFloat64(out_vrs)))
        grade = fmu.getInt32([vr["grade"]])[0]
        rows.append({"time_s": t, "amplitude_kn": amplitude, "grade": grade, **values})
        wob_sum.setdefault(amplitude, []).append(values["wob"])
        if k % per_period == 0:
            print(
                f"{t:7.2f} {amplitude:15.2f} {values['wob']:9.3f} "
                f"{values['rms_max']:15.3f} {grade:5d}"
            )
            # The control law: climb while the grade allows, back off when not.
            if grade > args.max_grade:
                amplitude = max(0.0, amplitude - args.amplitude_step)
            else:
                amplitude = min(amplitude_max, amplitude + args.amplitude_step)
            fmu.setFloat64([vr["amplitude"]], [amplitude])
    fmu.terminate()
    fmu.freeInstance()

    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    best = max(wob_sum, key=lambda a: sum(wob_sum[a]) / len(wob_sum[a]))
    mean = sum(wob_sum[best]) / len(wob_sum[best])
    print(
        f"best amplitude held: {best:.2f} kN, mean WOB there {mean:.3f} "
        f"{unit['wob']}; last grade {rows[-1]['grade']}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
