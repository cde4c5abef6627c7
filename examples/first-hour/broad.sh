# BROAD (Laidig et al. 2021, CC BY 4.0): 22 trials, 83 MB, checked against published checksums.
scripts/get-broad.sh data/broad
export AFCKF_BROAD_DIR=$PWD/data/broad

# Five filters on every trial: per-trial and per-motion-class tables, a chart, results.json.
afckf broad --filter vqf,mekf,afckf,madgwick,valenti --out results/broad
head -20 results/broad/README.md
