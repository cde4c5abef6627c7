"""Batch throughput of Filter.run, samples per second, on the flight BM_Step/<filter>/damaged times.

python3 throughput.py [--filters madgwick,afckf,vqf] [--repetitions 5] [--duration 60]

The trial is afckf_bench's `damaged`: the simulator's damaged-rotor flight, seed 1, 60 s at
512 Hz. Each repetition runs the whole trial once; the medians of wall-clock and CPU time (the
machine may be shared; afckf_bench prints both as well) are printed as samples per second
and as ns per sample, the unit of `afckf_bench --benchmark_filter=BM_Step`.
"""
import argparse
import statistics
import time

import afckf

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--filters", default="madgwick,afckf,vqf")
parser.add_argument("--repetitions", type=int, default=5)
parser.add_argument("--duration", type=float, default=60.0, help="flight length, s (60: the benchmark's)")
args = parser.parse_args()

trial = afckf.simulate("damaged-rotor", seed=1, duration=args.duration)
n = len(trial["t"])
print(f"trial {trial['name']}: {n} samples; median of {args.repetitions} runs")
print("| filter | samples/s (wall) | ns/sample (wall) | samples/s (CPU) | ns/sample (CPU) |\n|---|---:|---:|---:|---:|")
for name in args.filters.split(","):
    f = afckf.Filter(name, sensor=trial["sensor"])
    wall, cpu = [], []
    for _ in range(args.repetitions):
        start_wall, start_cpu = time.perf_counter(), time.process_time()
        f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"])
        wall.append(time.perf_counter() - start_wall)
        cpu.append(time.process_time() - start_cpu)
    w, c = statistics.median(wall), statistics.median(cpu)
    print(f"| {name} | {n / w:.4g} | {1e9 * w / n:.1f} | {n / c:.4g} | {1e9 * c / n:.1f} |")
