"""Read a trial, run two filters on it and print their errors (python3 quickstart.py [TRIAL])."""
import sys

import afckf

# A BROAD .hdf5 or project .csv trial; without one, a simulated 20 s damaged-rotor flight.
# Its fields are NumPy arrays: t (N,), gyr, acc, mag (N, 3), truth (N, 4), eval (N,) bool.
trial = afckf.read_trial(sys.argv[1]) if len(sys.argv) > 1 else afckf.simulate("damaged-rotor", seed=1, duration=20)
for name in ("madgwick", "afckf"):
    f = afckf.Filter(name, sensor=trial["sensor"])  # default parameters; params={...} sets some
    q = f.run(trial["gyr"], trial["acc"], trial["mag"], trial["mag_fresh"], trial["t"])  # (N, 4) w, x, y, z
    m = afckf.metrics(q, trial["truth"], trial["eval"])  # the names and numbers of `afckf eval`
    e = afckf.errors(q, trial["truth"])  # per sample, deg: total, heading, inclination, roll, pitch, yaw
    worst = e["total"][trial["eval"]].max()
    print(f"{trial['name']} {name}: Euler RMS roll {m['roll_rms_deg']:.2f} pitch {m['pitch_rms_deg']:.2f} "
          f"yaw {m['yaw_rms_deg']:.2f} deg; BROAD total {m['total_rmse_deg']:.2f} deg (worst sample {worst:.2f})")
