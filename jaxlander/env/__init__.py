"""The environment: gymnasium's LunarLander-v3 with the paper's uncertainties, and everything the
one Python env loop needs around it.

  options        EnvOptions: noise, failure, force (or a mixture), gymnasium kwargs, validated
  mixture        ConditionMixture: a distribution over those conditions, one draw per episode
  wrappers       one gymnasium wrapper per uncertainty, each with its own RNG, and the mixture's
  forces         the paper's six random-force regimes, in engine-power units
  gymnasium_env  the reference env: gymnasium's own LunarLander under those wrappers
  make           make_env / make_vec_env (picks a backend)
  backends/      lean (batched, bit-identical), lean_mp / gymnasium_mp (2 processes), envpool
  rollout        the env loop's bookkeeping: NEXT_STEP autoreset masking, episode statistics
  seeding        training and evaluation env seeds, disjoint
  heuristic      gymnasium's hand-written controller as a batched reference agent
  flags          the env's command-line flags (--noise ... --backend) and the options they name

May import: gymnasium, numpy, jaxlander.lander, jaxlander.io, jaxlander.arguments. Never
jaxlander.agents (learners get sizes from jaxlander.lander) and nothing above (train, analysis,
sweep, bench, cli).
"""
