# Four filters on one BROAD trial, with their traces: per sample the estimate, its errors and
# each filter's internal signals. --plot draws each trace as a strip chart
# (traces/<trial>.<filter>.trace.png) and the filters' errors overlaid (traces/<trial>.compare.png).
trial=15_undisturbed_fast_translation_A
afckf eval --data "$AFCKF_BROAD_DIR/$trial.hdf5" --filter vqf,mekf,afckf,madgwick --trace traces --plot

# Their total error over the whole trial in one figure, errors.png (--from/--to zoom in).
afckf plot --compare traces/$trial.*.trace.csv --columns err_total_deg --out errors
