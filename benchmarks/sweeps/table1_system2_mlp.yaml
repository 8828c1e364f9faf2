# The paper's three agents trained in the paper's own environment (system2's Zemax-fitted MLP), three training
# seeds each, system1_agent_paper_mlp.pt's recipe (150 000 steps, 0.25 updates per step).
# python -m rl.sweep benchmarks/sweeps/table1_system2_mlp.yaml --cpus 2   (9 trials of 15-25 minutes on one core)
# Its trials' best.pt are the agent rows of results/table1_system2_mlp (benchmarks.reproduce table1-system2-mlp).
name: table1_system2_mlp
base:
  beamline: beamlines/system2.yaml
  backend: surrogate
  surrogate: checkpoints/surrogates/system2_zemax.pt
  total_steps: 150000
  updates_per_step: 0.25
  ddpg: {clip_target: false}
grid:
  agent: [attention, no-attention, ddpg]
seeds: [0, 1, 2]
evaluate: {pairs: 500, pair_seed: 0, max_steps: 10}
