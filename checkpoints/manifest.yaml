# The checkpoints the repository ships: python -m rl.checkpoints list [--verify]
# Each: its role, the SHA-256 of the file, the beamline file it was made for and that file's physics hash, the
# command that made it (today's options for the recipe of that commit; agents are exported policy-only from
# the run's best.pt), the commit and date it was made, and its figures on pairs or samples it never saw.
# tests/test_manifest.py fails when a checkpoint in the tree is not here, or does not load with its hash.
# Older checkpoints (every agent of the experiments in docs/experiments.md): checkpoints/README.md.
checkpoints:
- name: system1_agent
  kind: agent
  file: checkpoints/agents/system1_agent.pt
  role: 'system1 agent for the drawing: the one to use on beamlines/system1.yaml (trained past the camera''s edge)'
  sha256: e4f244bab8f6e7ee2db229983a8a6c97a84546227ce94de370a6952708442d77
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m rl.train --beamline beamlines/system1.yaml --agent attention --seed 42 --total-steps 130000 --camera-scale 3 --run-dir runs/system1_agent && python -m rl.checkpoints export runs/system1_agent/best.pt
    checkpoints/agents/system1_agent.pt
  commit: 559164e
  date: '2026-12-15'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.984
      '0.1': 0.998
    avg_k:
      '0.05': 2.444
      '0.1': 1.982
    beam_lost: 0.006
    command: python -m rl.evaluate checkpoints/agents/system1_agent.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system1_agent_calibrated
  kind: agent
  file: checkpoints/agents/system1_agent_calibrated.pt
  role: 'system1 agent for a calibrated machine: trained only on the twin calibrated to 300 samples, never on the machine'
  sha256: b845fdc1ac5533f9abf69374aeae062327599239169994ade7de42aabcc15991
  beamline: beamlines/system1_calibrated_300.yaml
  beamline_sha256: 1a3580f9e3da6d3ceeb4fc61962083781447a6a0f367a6ecd5e3626844801b0d
  command: python -m rl.train --beamline beamlines/system1_calibrated_300.yaml --agent attention --seed 42 --total-steps 130000 --camera-scale 3 --run-dir runs/system1_agent_calibrated && python -m rl.checkpoints
    export runs/system1_agent_calibrated/best.pt checkpoints/agents/system1_agent_calibrated.pt
  commit: 1caa0cf
  date: '2026-12-15'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.99
      '0.1': 0.996
    avg_k:
      '0.05': 2.446
      '0.1': 1.964
    beam_lost: 0.004
    command: python -m rl.evaluate checkpoints/agents/system1_agent_calibrated.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system1_agent_paper_mlp
  kind: agent
  file: checkpoints/agents/system1_agent_paper_mlp.pt
  role: system1 agent trained on the paper's own environment (the MLP fitted to its Zemax samples)
  sha256: e68604be59eb0690a9e9f2aaa5a86602a2328a496d17949bc3ca387f7a985c16
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m rl.train --beamline beamlines/system1.yaml --backend surrogate --surrogate checkpoints/surrogates/system1_zemax.pt --agent attention --seed 42 --total-steps 150000 --updates-per-step
    0.25 --no-clip-target --run-dir runs/system1_agent_paper_mlp && python -m rl.checkpoints export runs/system1_agent_paper_mlp/best.pt checkpoints/agents/system1_agent_paper_mlp.pt
  commit: 5c2377e
  date: '2026-12-13'
  held_out:
    judge: its training beamline (surrogate, checkpoints/surrogates/system1_zemax.pt)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.636
      '0.1': 0.882
    avg_k:
      '0.05': 6.6
      '0.1': 4.006
    beam_lost: 0.002
    command: python -m rl.evaluate checkpoints/agents/system1_agent_paper_mlp.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system1_paper_recipe_attention
  kind: agent
  file: checkpoints/agents/system1_paper_recipe_attention.pt
  role: 'the actor ablation on system1, the paper''s recipe: attention actor (the agent most tests and examples use)'
  sha256: efe04c295ccdec63a5ff21517c9cb50be89c3c7db7e17ee734089006d5007006
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m rl.train --beamline beamlines/system1.yaml --agent attention --seed 42 --total-steps 150000 --updates-per-step 0.25 --no-clip-target --run-dir runs/system1_paper_recipe_attention &&
    python -m rl.checkpoints export runs/system1_paper_recipe_attention/best.pt checkpoints/agents/system1_paper_recipe_attention.pt
  commit: 6f620dc
  date: '2026-12-13'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.762
      '0.1': 0.91
    avg_k:
      '0.05': 4.864
      '0.1': 2.924
    beam_lost: 0.0
    command: python -m rl.evaluate checkpoints/agents/system1_paper_recipe_attention.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system1_paper_recipe_no_attention
  kind: agent
  file: checkpoints/agents/system1_paper_recipe_no_attention.pt
  role: 'the actor ablation on system1, the paper''s recipe: without attention (1/N of each step per DOF)'
  sha256: a7a6e071263893bf5f1667230ae8b9c2b2223061ab3a46bbf610ed94f2925d72
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m rl.train --beamline beamlines/system1.yaml --agent no-attention --seed 42 --total-steps 150000 --updates-per-step 0.25 --no-clip-target --run-dir runs/system1_paper_recipe_no_attention
    && python -m rl.checkpoints export runs/system1_paper_recipe_no_attention/best.pt checkpoints/agents/system1_paper_recipe_no_attention.pt
  commit: 6f620dc
  date: '2026-12-13'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.632
      '0.1': 0.85
    avg_k:
      '0.05': 7.64
      '0.1': 6.25
    beam_lost: 0.0
    command: python -m rl.evaluate checkpoints/agents/system1_paper_recipe_no_attention.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system1_paper_recipe_ddpg
  kind: agent
  file: checkpoints/agents/system1_paper_recipe_ddpg.pt
  role: 'the actor ablation on system1, the paper''s recipe: plain DDPG actor'
  sha256: 13ee8c2fceca4f0da8d28aed77e3a513c35123965556757313a8df58c0a4e175
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m rl.train --beamline beamlines/system1.yaml --agent ddpg --seed 42 --total-steps 150000 --updates-per-step 0.25 --no-clip-target --run-dir runs/system1_paper_recipe_ddpg && python -m
    rl.checkpoints export runs/system1_paper_recipe_ddpg/best.pt checkpoints/agents/system1_paper_recipe_ddpg.pt
  commit: 6f620dc
  date: '2026-12-13'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.302
      '0.1': 0.662
    avg_k:
      '0.05': 8.42
      '0.1': 5.778
    beam_lost: 0.016
    command: python -m rl.evaluate checkpoints/agents/system1_paper_recipe_ddpg.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system2_agent
  kind: agent
  file: checkpoints/agents/system2_agent.pt
  role: 'system2 agent for the drawing: the one to use on beamlines/system2.yaml (the goal error as an input)'
  sha256: aa005d9a08bd473bead1d80795f657eef3e6bd1ca00980285eb5893d10d6a873
  beamline: beamlines/system2.yaml
  beamline_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  command: python -m rl.train --beamline beamlines/system2.yaml --agent attention --seed 42 --total-steps 250000 --goal-error --run-dir runs/system2_agent && python -m rl.checkpoints export runs/system2_agent/best.pt
    checkpoints/agents/system2_agent.pt
  commit: a93bacd
  date: '2026-12-15'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.7
      '0.1': 0.908
    avg_k:
      '0.05': 6.636
      '0.1': 4.404
    beam_lost: 0.002
    command: python -m rl.evaluate checkpoints/agents/system2_agent.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system2_agent_calibrated
  kind: agent
  file: checkpoints/agents/system2_agent_calibrated.pt
  role: 'system2 agent for a calibrated machine: trained on the twin calibrated to 300 samples, randomised with system2''s spec'
  sha256: 504d01c41ecc4591d9f8d4c35b137cf2724f07e1d279d2b7b79d819f954b0594
  beamline: beamlines/system2_calibrated_300.yaml
  beamline_sha256: 1d4a07326b7da4b559f549ca89ed2d50060272d66e7a22b42fef9899eeb768f4
  command: python -m rl.train --beamline beamlines/system2_calibrated_300.yaml --agent attention --seed 42 --total-steps 130000 --goal-error --randomize beamlines/randomization_system2.yaml --run-dir runs/system2_agent_calibrated
    && python -m rl.checkpoints export runs/system2_agent_calibrated/best.pt checkpoints/agents/system2_agent_calibrated.pt
  commit: dae701a
  date: '2026-12-15'
  held_out:
    judge: its training beamline (raytrace)
    pairs: 500
    pair_seed: 0
    max_steps: 10
    training_seed: 42
    coverage:
      '0.05': 0.828
      '0.1': 0.946
    avg_k:
      '0.05': 5.276
      '0.1': 3.45
    beam_lost: 0.0
    command: python -m rl.evaluate checkpoints/agents/system2_agent_calibrated.pt --episodes 500 --epsilon EPS --max-steps 10 --seed 0
    measured: 2026-12-16, 2a82bac
- name: system1_twin
  kind: surrogate
  file: checkpoints/surrogates/system1_twin.pt
  role: 'the paper''s MLP distilled from the system1 twin (50 000 traced samples): a fast stand-in for the tracer'
  sha256: fb4480f143490a6384f652a06202d07cd9f7e44b934c936a27f3cca65772c65a
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m optics_twin.surrogate fit beamlines/system1.yaml --samples 50000 --out runs/system1_twin.pt && cp runs/system1_twin.pt checkpoints/surrogates/system1_twin.pt
  commit: 49aa891
  date: '2026-12-14'
  held_out:
    samples: 5000
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.00404
    wmae_fraction_below_mm:
      '0.01': 0.958
      '0.05': 1.0
      '0.1': 1.0
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system1_twin.pt
- name: system2_twin
  kind: surrogate
  file: checkpoints/surrogates/system2_twin.pt
  role: the paper's MLP distilled from the system2 twin (50 000 traced samples)
  sha256: dcfeef31a700aad99415fe704f3628d516e1a2e1200c8312569306637fb34b90
  beamline: beamlines/system2.yaml
  beamline_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  command: python -m optics_twin.surrogate fit beamlines/system2.yaml --samples 50000 --out runs/system2_twin.pt && cp runs/system2_twin.pt checkpoints/surrogates/system2_twin.pt
  commit: 49aa891
  date: '2026-12-14'
  held_out:
    samples: 5000
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.01517
    wmae_fraction_below_mm:
      '0.01': 0.426
      '0.05': 0.972
      '0.1': 0.991
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system2_twin.pt
- name: system1_zemax
  kind: surrogate
  file: checkpoints/surrogates/system1_zemax.pt
  role: 'the paper''s own environment for system1: the MLP fitted to its Zemax samples'
  sha256: 9521b2454a194a672eb883e2d25bd4337a468ef27d8a074c028bbb8c10543de5
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m optics_twin.surrogate fit beamlines/system1.yaml --data data/reference/system1_zemax.npz --out runs/system1_zemax.pt && cp runs/system1_zemax.pt checkpoints/surrogates/system1_zemax.pt
  commit: 369e6a7
  date: '2026-12-14'
  held_out:
    samples: 286
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.01408
    wmae_fraction_below_mm:
      '0.01': 0.456
      '0.05': 0.972
      '0.1': 1.0
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system1_zemax.pt
- name: system1_zemax_paper
  kind: surrogate
  file: checkpoints/surrogates/system1_zemax_paper.pt
  role: 'system1''s Zemax samples fitted as the paper''s code fits them (every row regressed, raw states, constant lr,
    last epoch), for system1 with the paper''s moves: the network of benchmarks/sweeps/table1_system1_paper_network.yaml'
  sha256: 8aea03ddcd8308692005a5f087b8a2a0fe7623fa067383232630b1f09977a9b3
  beamline: beamlines/system1_paper_moves.yaml
  beamline_sha256: c0c53f35b8edbe0fafae2a41d56a6f7711da45fb688f959cff0091419ecdb5ea
  command: python -m optics_twin.surrogate fit beamlines/system1_paper_moves.yaml --data data/reference/system1_zemax.npz --recipe paper --lr 1e-3 --batch-size 64 --epochs 400 --out runs/system1_zemax_paper.pt && cp runs/system1_zemax_paper.pt checkpoints/surrogates/system1_zemax_paper.pt
  commit: 9627aa4
  date: '2026-12-25'
  held_out:
    samples: 286
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.02323
    wmae_fraction_below_mm:
      '0.01': 0.094
      '0.05': 0.969
      '0.1': 0.997
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system1_zemax_paper.pt
- name: system2_zemax
  kind: surrogate
  file: checkpoints/surrogates/system2_zemax.pt
  role: 'the paper''s own environment for system2: the MLP fitted to its Zemax samples'
  sha256: 39088291405c72a2d5bd9bf2938bde549cd839ae94b9862335fc9e826ba149d4
  beamline: beamlines/system2.yaml
  beamline_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  command: python -m optics_twin.surrogate fit beamlines/system2.yaml --data data/reference/system2_zemax.npz --out runs/system2_zemax.pt && cp runs/system2_zemax.pt checkpoints/surrogates/system2_zemax.pt
  commit: 369e6a7
  date: '2026-12-14'
  held_out:
    samples: 363
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.23622
    wmae_fraction_below_mm:
      '0.01': 0.0
      '0.05': 0.084
      '0.1': 0.327
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system2_zemax.pt
- name: system1_machine
  kind: surrogate
  file: checkpoints/surrogates/system1_machine.pt
  role: 'system1''s machine stand-in: the MLP fitted to the transfer split''s machine part only (never used to calibrate)'
  sha256: 29e43b6a38af5b8d1172505deb365b66467ceb8d68e9d64304bf6df7f34cc304
  beamline: beamlines/system1.yaml
  beamline_sha256: ff2141563c32f0d33e1f0b7f9ee13d8702d891e998bd96d1a0accaac629e1091
  command: python -m rl.transfer prepare --system system1
  commit: 369e6a7
  date: '2026-12-14'
  held_out:
    samples: 256
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.01563
    wmae_fraction_below_mm:
      '0.01': 0.363
      '0.05': 0.969
      '0.1': 0.992
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system1_machine.pt
- name: system2_machine
  kind: surrogate
  file: checkpoints/surrogates/system2_machine.pt
  role: 'system2''s MLP machine stand-in (off by more than epsilon: system2''s judge is beamlines/system2_machine_twin.yaml)'
  sha256: c7769530d7af372a75a87f6d44960030fd5b5aeeb16d17ae5cdd7d75413ae89b
  beamline: beamlines/system2.yaml
  beamline_sha256: 43708a587019ff2b60848801169c93fef61919d8f47e3f2275fb296c0ee5b44a
  command: python -m rl.transfer prepare --system system2
  commit: 02bbe7b
  date: '2026-12-15'
  held_out:
    samples: 333
    split: 10 % held out of the fit, seed 0
    wmae_mean_mm: 0.2375
    wmae_fraction_below_mm:
      '0.01': 0.0
      '0.05': 0.047
      '0.1': 0.245
    command: python -m optics_twin.surrogate report checkpoints/surrogates/system2_machine.pt
