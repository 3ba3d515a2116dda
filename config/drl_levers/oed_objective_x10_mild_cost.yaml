# A lever: the OED objective at 10x the scale (2000: a late star block pays ~0.6, so
# it stands out of the required-sequence rewards) with a milder star-time cost: 1e-5 per
# second is a tenth of a late block's value per second (2000 x 5e-8);
# oed_objective_star_cost.yaml priced it at half and went down to 37 % of the horizon on stars.
reward:
  partial:
    scale: 0.0
  star_second: 1.0e-5
  oed_potential:
    scale: 2000.0
    gamma: 1.0
    criterion: log_a
    a_cap: 1.0
