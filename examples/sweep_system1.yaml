# A sweep of rl.train recipes: python -m rl.sweep examples/sweep_system1.yaml [--cpus N | --address auto]
# Two values of the hindsight ratio x three training seeds = 6 trials (run folders under runs/sweeps/system1_her/trials),
# each system1_agent's recipe at 130k steps (about 20 minutes on one core); the table scores every trial's best
# checkpoint on 500 held-out pairs (pair seed 0) and gives mean +- std over the seeds per recipe (docs/sweeps.md).
name: system1_her
base:
  beamline: beamlines/system1.yaml
  total_steps: 130000
  camera_scale: 3
grid:
  her_ratio: [0.5, 0.8]
seeds: [0, 1, 2]
evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}
