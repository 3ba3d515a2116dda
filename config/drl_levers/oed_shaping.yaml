# A lever: the paper's J' reward kept, plus potential-based shaping from the OED
# state with gamma = ppo.gamma (0.99), which leaves the optimal policy as it is and only
# adds a dense, noise-free signal per star block.
reward:
  oed_potential:
    scale: 200.0
    gamma: 0.99
    criterion: log_a
    a_cap: 1.0
