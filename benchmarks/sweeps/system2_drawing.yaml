# system2's attention agent on the drawing (the traced twin), the recipe of checkpoints/agents/system2_agent.pt
# (250 000 steps, the goal error as an input), three training seeds: issue 37's ">= 0.90 / >= 0.60 at eps 0.1 /
# 0.05 in the mean over seeds". About an hour per trial on one core, two at a time:
# python -m rl.sweep benchmarks/sweeps/system2_drawing.yaml --cpus 2
name: system2_drawing
base:
  beamline: beamlines/system2.yaml
  total_steps: 250000
  ddpg: {goal_error: true, clip_target: true}
grid:
  agent: [attention]
seeds: [0, 1, 2]
evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}
