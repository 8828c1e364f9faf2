# The paper's agents trained as its code trains them in its environment (system1's Zemax-fitted MLP): its goals
# (rl.train --paper-goals) and moves that may leave the DOF ranges (its code adds them unbounded; here the
# motors' travel is three times the ranges, rl.train --travel 3, where 99.2 % of those goals are reachable
# within 0.1 mm: benchmarks/paper_goals.py). Same recipe otherwise: 150 000 steps x 0.25 updates per step.
# python -m rl.sweep benchmarks/sweeps/table1_system1_mlp_paper_protocol.yaml --cpus 2
# Its trials' best.pt are the agent rows of results/table1_system1_mlp_paper_protocol.
name: table1_system1_mlp_paper_protocol
base:
  beamline: beamlines/system1.yaml
  backend: surrogate
  surrogate: checkpoints/surrogates/system1_zemax.pt
  paper_goals: data/reference/system1_zemax.npz
  travel: 3.0
  total_steps: 150000
  updates_per_step: 0.25
  ddpg: {clip_target: false}
grid:
  agent: [attention, no-attention, ddpg]
seeds: [0, 1, 2]
evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}
