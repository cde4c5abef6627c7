# The paper's case: a quadcopter with one rotor lost, spinning at about 15 rad/s (simulated;
# the paper's logs are not public). Started at the true attitude, as in the paper.
afckf eval --data sim:damaged-rotor:1:20 --filter afckf,afckf_paper,madgwick,valenti,roetenberg,vqf --init truth

# The paper's Tables I-V and Figures 2-7 on five seeds: afckf paper --out results/paper
