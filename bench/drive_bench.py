"""One sample through the CiA 402 drive against one step of the motor model, side by side.

Run by hand:  .venv/bin/python bench/drive_bench.py [--samples 5000]
The drive side is what the drive node and `ergoskel replay --drive canopen` do per
command: the master's RPDO and SYNC out on python-can's virtual bus, the simulated
drive's three TPDOs back (it steps the same DC-motor model), the answer decoded.
Printed, measured in this one run: wall time per sample (p50, p99, max), CPU per sample
of this process (master and simulated drive share it), and the ratio to the model's
step alone. A real bus adds its wire time (at 1 Mbit/s about 0.5 ms for the four
frames and the SYNC) and takes away the simulator's CPU.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from ergoskel_drive.plant import DrivePlant, replay_params
from ergoskel_motor_sim.dc_motor import DcMotor


def commands(n: int):
    k = np.arange(n)
    return (6.0 * np.sin(0.03 * k)).tolist(), (1e-3 * np.cos(2e-3 * k)).tolist()


def timed(step, n: int) -> tuple[np.ndarray, float]:
    current, rate = commands(n)
    wall = np.empty(n)
    cpu0 = time.process_time()
    for k in range(n):
        t0 = time.perf_counter()
        step(current[k], rate[k])
        wall[k] = time.perf_counter() - t0
    return wall, (time.process_time() - cpu0) / n


def row(name: str, wall: np.ndarray, cpu_s: float) -> str:
    p50, p99 = np.percentile(wall, [50, 99]) * 1e6
    return (f'{name:34s} {p50:9.1f} {p99:9.1f} {wall.max() * 1e6:9.1f} '
            f'{cpu_s * 1e6:12.1f}')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--samples', type=int, default=5000)
    n = ap.parse_args().samples

    motor = DcMotor()
    model_wall, model_cpu = timed(motor.step, n)
    with DrivePlant(replay_params(channel='ergoskel_bench')) as plant:
        plant.configure()
        plant.activate()
        plant.step(0.0, 0.0)  # enable outside the timing
        drive_wall, drive_cpu = timed(plant.step, n)
        faults = [f'{f.kind}: {f}' for f in plant.faults]
    print(f'{n} samples each, this process alone (master + simulated drive for the drive)')
    print(f'{"":34s} {"p50 us":>9s} {"p99 us":>9s} {"max us":>9s} {"CPU us/sample":>12s}')
    print(row('motor model step (DcMotor)', model_wall, model_cpu))
    print(row('CiA 402 drive over virtual CAN', drive_wall, drive_cpu))
    ratio = np.median(drive_wall) / np.median(model_wall)
    print(f'drive / model: {ratio:.0f}x wall at p50, {drive_cpu / model_cpu:.0f}x CPU')
    print(f'one sample of the drive at 1 kHz: {drive_cpu * 1e3 * 100:.0f} % of a core '
          f'(p99 {np.percentile(drive_wall, 99) * 1e3:.2f} ms of the 1 ms period)')
    print('drive faults: ' + (', '.join(faults) if faults else 'none'))


if __name__ == '__main__':
    main()
