# Tune Madgwick's gains on BROAD's rotation trials; the translation trials are scored, never
# tuned on (the report's "test" line gives the defaults and the tuned set on them).
afckf tune --filter madgwick --metric broad-total --max-evals 30 \
    --train broad:rotation --test broad:translation --out tuned
grep -v '^#' tuned/madgwick.ini

# The tuned set against the defaults on the disturbed trials, which neither run saw.
afckf eval --data broad:disturbed --filter madgwick --params-dir tuned | tail -1
afckf eval --data broad:disturbed --filter madgwick | tail -1
