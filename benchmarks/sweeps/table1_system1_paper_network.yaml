# The paper's three agents in an MLP fitted to system1's Zemax samples the way the paper's code fits it
# (checkpoints/surrogates/system1_zemax_paper.pt: `optics_twin.surrogate fit --recipe paper`), with its goals
# and its unbounded moves (travel 3), to measure how much of Table 1's gap is the network the agents train in.
# Same recipe as table1_system1_mlp_paper_protocol.yaml otherwise: 150 000 steps x 0.25 updates per step.
# python -m rl.sweep benchmarks/sweeps/table1_system1_paper_network.yaml --cpus 2
# Its trials' best.pt are the agent rows of results/table1_system1_paper_network.
name: table1_system1_paper_network
base:
  beamline: beamlines/system1.yaml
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
