# A lever: the OED objective (oed_objective.yaml) plus a cost per second of star
# time, set at about half the marginal value of a late A-optimal star block
# (200 x 5e-8 per second = 1e-5): blocks worth less than that are not worth their time.
reward:
  partial:
    scale: 0.0
  star_second: 5.0e-6
  oed_potential:
    scale: 200.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
