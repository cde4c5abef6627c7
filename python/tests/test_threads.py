"""Filter.run releases the GIL, and one Filter used from two threads stays consistent."""

import threading

import numpy as np

import afckf

N = 400_000


def arrays(seed):
    rng = np.random.default_rng(seed)
    return rng.normal(0.0, 0.5, (N, 3)), np.array([0.0, 0.0, 9.81]) + rng.normal(0.0, 0.2, (N, 3))


def test_other_python_threads_run_while_a_filter_runs():
    gyr, acc = arrays(1)
    f = afckf.Filter("vqf", imu_rate_hz=500.0)
    counter, done = [0], threading.Event()

    def count():
        while not done.is_set():
            counter[0] += 1

    thread = threading.Thread(target=count)
    thread.start()
    try:
        before = counter[0]
        f.run(gyr, acc)
        during = counter[0] - before
    finally:
        done.set()
        thread.join()
    # With the GIL held the counting thread could not run at all during the call.
    assert during > 1000


def test_one_filter_run_from_two_threads_gives_each_its_serial_result():
    inputs = [arrays(2), arrays(3)]
    f = afckf.Filter("afckf", imu_rate_hz=500.0)
    serial = [f.run(g, a) for g, a in inputs]
    results = [None, None]

    def work(i):
        results[i] = f.run(*inputs[i])

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(r, s) for r, s in zip(results, serial))
