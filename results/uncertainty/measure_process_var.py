import json, time
from jaxlander.baselines import HeuristicAgent, RandomAgent
from jaxlander.experiments import clean_tracks, measure_process_var, best_process_var
from jaxlander.io import atomic_write_json
from jaxlander.provenance import provenance
t0=time.time()
tracks = {"heuristic": clean_tracks(HeuristicAgent(), num_envs=8, steps=2000, seed=0),
          "random": clean_tracks(RandomAgent(1), num_envs=8, steps=1000, seed=1)}
rows = measure_process_var(tracks)
best = best_process_var(rows)
for r in rows: print(r)
print("best", best)
atomic_write_json("results/uncertainty/filter_process_var.json", provenance(
    rows=rows, chosen_process_var=best, rule="lowest mean rmse/noise_sd over controllers and noise sds",
    tracks="clean LunarLander-v3, eval env seeds 0 (heuristic, 8 envs x 2000 steps) and 1 (random, 8 x 1000); synthetic x noise added",
    wall_time_s=round(time.time()-t0,1)))
