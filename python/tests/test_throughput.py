"""Batch throughput: a filter over 10^6 samples in well under a second."""

import time

import numpy as np

import afckf

N = 1_000_000


def test_madgwick_runs_a_million_samples_in_under_a_second():
    rng = np.random.default_rng(1)
    gyr = rng.normal(0.0, 0.5, (N, 3))
    acc = np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.2, (N, 3))
    mag = np.array([0.0, 20.0, -40.0]) + rng.normal(0.0, 0.5, (N, 3))
    f = afckf.Filter("madgwick", imu_rate_hz=500.0, sensor={"has_mag": True})
    f.run(gyr[:1000], acc[:1000], mag[:1000])  # warm the caches
    start = time.perf_counter()
    q = f.run(gyr, acc, mag)
    seconds = time.perf_counter() - start
    print(f"\nmadgwick: {N} samples in {seconds:.3f} s, {N / seconds:.3g} samples/s")
    assert q.shape == (N, 4) and np.isfinite(q).all()
    assert seconds < 1.0
