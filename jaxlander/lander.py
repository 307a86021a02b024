"""LunarLander-v3's sizes, the one fact that both env/ and agents/ need: they import it from
here."""

ENV_ID = "LunarLander-v3"
OBS_DIM = 8  # x, y, vx, vy, angle, angular velocity, left leg, right leg
N_ACTIONS = 4  # no-op, left engine, main engine, right engine
