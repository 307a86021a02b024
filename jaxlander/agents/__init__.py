"""The agents: pure learners over arrays, and the greedy agents they produce.

  discretize              the paper's aXbY state schemes (pure jnp)
  sarsa_config, dqn_spec  the learners' settings, each field declared once (no JAX: the
                          `train` flags are made from them)
  sarsa_learner, sarsa_agent  the jitted, vmapped population Sarsa step; the greedy table agent
  qnetwork, replay, dqn_learner  Flax MLP; JAX ring buffer; scan-batched (Double) DQN updates
  dqn_agent               the greedy Q-network agent
  belief, filter          QMDP belief over x bins; a Kalman filter on x
  belief_agents           agents acting on a belief over x (the paper's POMDP agent and beyond)
  baselines               the uniform random agent
  saved                   saved agents: .npz + JSON header, never a pickle

May import: jax, flax, optax, chex, numpy, jaxlander.lander, jaxlander.io, jaxlander.arguments
(the parsers a setting's metadata names). Never gymnasium or jaxlander.env: observation size
and action count come from jaxlander.lander.
"""
