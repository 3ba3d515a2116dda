# A lever: the noise-free OED objective instead of the paper's J'.
# Overrides of config/training.yaml's env section: drl_cli train --env-config <this file>.
# J' (one noise seed every 2 days) is off; the shaping gamma Phi(s') - Phi(s) with gamma 1
# sums to the drop in log A-criterion over the episode, so it is the objective, not only
# shaping. Late in an A-optimal month a star block lowers log A by ~5e-8 per second of star
# time (measured, /tmp/marg.py in the issue's notes), so with scale 200 a block pays ~0.06.
reward:
  partial:
    scale: 0.0
  oed_potential:
    scale: 200.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
