# The attention agent of benchmarks/sweeps/table1_system1_mlp.yaml, trained on the paper's goals: every target
# drawn as the paper's code draws them (each state component uniform in the box of the samples' states;
# rl.train --paper-goals, docs/benchmark.md). Same recipe otherwise: 150 000 steps x 0.25 updates per step.
# python -m rl.sweep benchmarks/sweeps/table1_system1_mlp_paper_goals.yaml --cpus 3
# Its trials' best.pt are the agent rows of results/table1_system1_mlp_paper_goals.
name: table1_system1_mlp_paper_goals
base:
  beamline: beamlines/system1.yaml
  backend: surrogate
  surrogate: checkpoints/surrogates/system1_zemax.pt
  paper_goals: data/reference/system1_zemax.npz
  total_steps: 150000
  updates_per_step: 0.25
  ddpg: {clip_target: false}
grid:
  agent: [attention]
seeds: [0, 1, 2]
evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}
