# Your recording as a CSV file: t (s), gyr_x..z (rad/s), acc_x..z (m/s^2), and when you have
# them mag_x..z (uT), the true attitude q_w..q_z and an eval flag (docs/cli.md, "Trial CSV
# format"). A simulated hand-held recording stands in for yours here.
afckf simulate --scenario handheld --seed 1 --duration 30 --out my_recording.csv

# Three filters, their errors against the truth columns (Euler RMS and BROAD RMSE, deg).
afckf eval --data my_recording.csv --filter vqf,madgwick,afckf

# Without truth the filters still run: the estimates are written, the metrics skipped.
cut -d, -f1-11 my_recording.csv > no_truth.csv
afckf eval --data no_truth.csv --filter vqf --estimates estimates
head -3 estimates/no_truth.vqf.csv
