# The paper's three agents in its environment for system1: an MLP fitted to system1's Zemax samples the way the
# paper's code fits it (checkpoints/surrogates/system1_zemax_paper.pt: `optics_twin.surrogate fit --recipe paper`),
# its goals, and its moves: one unit of action moves a DOF 1 mm or 1 degree (beamlines/system1_paper_moves.yaml),
# unclipped in its code, here to 3x the ranges. 150 000 steps x 0.25 updates per step, no TD-target clip.
# python -m rl.sweep benchmarks/sweeps/table1_system1_paper_network.yaml --cpus 2
# Its trials' best.pt are the agent rows of results/table1_system1_paper_network.
name: table1_system1_paper_network
base:
  beamline: beamlines/system1_paper_moves.yaml
  backend: surrogate
  surrogate: checkpoints/surrogates/system1_zemax_paper.pt
  paper_goals: data/reference/system1_zemax.npz
  travel: 3.0
  total_steps: 150000
  updates_per_step: 0.25
  ddpg: {clip_target: false}
grid:
  agent: [attention, no-attention, ddpg]
seeds: [0, 1, 2]
evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}
