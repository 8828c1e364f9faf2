#!/usr/bin/env bash
# One-shot GPU check, for the first machine with a CUDA device (about 5 minutes): tracer throughput at
# batch 1 .. 4096, a short training run on the GPU, the tests that take --device cuda. Run from the
# repository root with the project's venv active and a CUDA build of the pinned torch installed:
#   pip install torch==2.13.0 --index-url https://download.pytorch.org/whl/cu126
#   bash benchmarks/gpu_check.sh > gpu_check.txt 2>&1
set -euo pipefail
python - <<'PY'
import torch
assert torch.cuda.is_available(), "no CUDA device: this check is for a GPU machine"
print("device:", torch.cuda.get_device_name(0), "torch", torch.__version__)
PY
echo "== tracer throughput (float64 and float32), system1 and system2"
python benchmarks/trace_speed.py --device cuda --threads 1 --batches 1 64 512 4096 || true
echo "== the same configurations on CPU and GPU agree"
python - <<'PY'
import numpy as np, torch, optics_twin
for path in ("beamlines/system1.yaml", "beamlines/system2.yaml"):
    bl = optics_twin.load(path)
    d = np.random.default_rng(0).uniform(*bl.dof_bounds, (256, len(bl.dofs)))
    cpu, vc = bl.state(d)
    gpu, vg = bl.state(torch.as_tensor(d, device="cuda"), device="cuda")
    gpu = gpu.cpu().numpy()
    print(path, "max |cpu - gpu| state (mm):", float(np.abs(cpu - gpu)[vc].max()), "valid agree:", bool((vc == vg.cpu().numpy()).all()))
PY
echo "== a short training run on the GPU (system1, 8000 transitions)"
python -m rl.train --beamline beamlines/system1.yaml --device cuda --total-steps 8000 --eval-every 4000 \
    --eval-episodes 50 --run-dir runs/gpu-check --overwrite
python -m rl.evaluate runs/gpu-check/best.pt --device cuda --episodes 100 --epsilon 0.1
echo "== training throughput on the GPU"
python benchmarks/train_speed.py --updates 300 || true

echo "done"
