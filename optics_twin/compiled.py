"""A beamline's spot states through ``torch.compile``: the same answer as :meth:`Beamline.state`, faster.

Eager torch pays a fixed cost for each of the ~500 small operations of one trace (about 1-3 ms
whatever the ray count) and sends every intermediate array through memory. Compiled, the poses, each
mirror's intersection, aperture test and reflection, and the spot's moments become a dozen fused
loops. Compiled code is specialised to its batch size, so a batch is padded (with nominal
configurations, whose answers are dropped) up to the next of a few fixed sizes, ``buckets``, and one
larger than the largest is cut into pieces of that size (at most 64k rays a piece, where the fused
loops' arrays still fit the cache): at most ``len(buckets)`` compilations, each
20-40 s on a 2-core CPU the first time a process meets it (inductor keeps the kernels in its on-disk
cache, so a later process starts faster). Symbolic batch sizes (``torch.compile(dynamic=True)``)
compile once but ran half as fast.

Numbers agree with the eager tracer to rounding (the fused arithmetic is ordered differently): at most
1.6e-14 mm in float64 on system1 and system2 (``benchmarks/trace_speed.py --compiled``);
``tests/test_compiled.py`` holds 1e-12 mm. Use it where the same beamline is traced
many times without gradients (benchmarks, large sweeps, an environment's steps); where gradients are
wanted (calibration, the model-based aligner) it hands over to the eager tracer.
"""

from __future__ import annotations

from typing import Any

import torch

from optics_twin.beamline import Beamline
from optics_twin.ellipse import centred_on, spot_stats
from optics_twin.errors import BeamlineError
from optics_twin.tracer import trace

_RAYS_PER_CALL = 2**16
"""Most configurations x rays in one compiled call: each mirror's fused loop still stores the rays, and
up to ~64k rays its arrays stay in the cache. Measured at 64 system2 configurations (4096 rays each) on
2 cores: pieces of 16, 5.6e7 interactions/s; of 64, 4.1e7."""


class CompiledStates:
    """``states, valid = CompiledStates(beamline)(dofs)``: :meth:`Beamline.state` through ``torch.compile``.

    Args:
        beamline: the beamline to trace.
        n_rays: rays per configuration (default: the YAML's ``rays``); ``seed`` as in :meth:`Beamline.rays`.
        dtype, device: of the trace (float64 on the CPU by default).
        buckets: the batch sizes compiled, ascending; a batch is padded to the smallest that holds it,
            one larger than the largest goes through in pieces of it. Sizes of more than
            :data:`_RAYS_PER_CALL` rays are dropped (system2's 4096 rays keep 1, 4 and 16).
    """

    def __init__(
        self,
        beamline: Beamline,
        *,
        n_rays: int | None = None,
        seed: int | None = None,
        dtype: torch.dtype = torch.float64,
        device=None,
        buckets: tuple[int, ...] = (1, 4, 16, 64),
    ):
        if not buckets or any(b < 1 for b in buckets) or list(buckets) != sorted(set(buckets)):
            raise ValueError(f"buckets must be distinct positive batch sizes in ascending order, got {buckets}")
        if any(d.is_shape for d in beamline.dofs) or beamline._local_turns:
            raise BeamlineError(
                f"{beamline.path}: the compiled tracer moves poses linearly only; this beamline has shape DOFs "
                "or motors that turn elements about their own axes (motion: local): use Beamline.state"
            )
        self.beamline = beamline
        self.n_rays = n_rays or beamline.n_rays
        self.seed = seed
        self.dtype = dtype
        self.device = torch.device(device or "cpu")
        self._origins, self._directions = beamline.rays(self.n_rays, seed, dtype, self.device)
        self._chief = beamline.chief_ray_start(dtype, self.device) if beamline.centre == "chief_ray" else None
        self._nominal, self._selection = beamline.pose_tensors(dtype, self.device)
        self._min_rays = beamline.min_arrived(self.n_rays)
        self.buckets = tuple(int(b) for b in buckets if b * self.n_rays <= _RAYS_PER_CALL) or (1,)
        # dynamo's limit of compiled versions is per function, shared by every instance of this class:
        # room for a few beamlines x buckets x dtypes
        torch._dynamo.config.recompile_limit = max(torch._dynamo.config.recompile_limit, 64)
        # on the CPU, inductor's C++ wrapper calls the kernels without Python in between: 0.65 ms
        # instead of 0.86 ms for one system2 configuration, for ~10 s more compilation
        options: dict[str, Any] | None = {"cpp_wrapper": True} if self.device.type == "cpu" else None
        self._compiled = torch.compile(self._traced_states, dynamic=False, fullgraph=True, options=options)

    def _traced_states(self, dofs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        poses = self._nominal + torch.einsum("bj,jkf->bkf", dofs, self._selection)
        result = trace(
            self.beamline.mirrors, self.beamline.detector, self._origins, self._directions, poses[:, :-1], poses[:, -1]
        )
        stats = spot_stats(result.u, result.v, result.arrived, self._min_rays)
        if self._chief is None:
            return stats.state, stats.valid
        chief = trace(self.beamline.mirrors, self.beamline.detector, *self._chief, poses[:, :-1], poses[:, -1])
        return centred_on(stats.state, stats.valid, chief.u[:, 0], chief.v[:, 0]), stats.valid

    def __call__(self, dofs):
        """Spot states for DOF vectors ``dofs`` (n, D) or (D,) (mm, degrees): ``(states (n, 4) mm, valid (n,))``.

        numpy in, numpy out; torch in, torch out, as :meth:`Beamline.state`. A torch input that requires
        gradients is traced by the eager tracer, which keeps the autograd graph.
        """
        beamline = self.beamline
        if isinstance(dofs, torch.Tensor) and dofs.requires_grad and torch.is_grad_enabled():
            return beamline.state(dofs, n_rays=self.n_rays, seed=self.seed, dtype=self.dtype, device=self.device)
        return beamline.states_in_pieces(dofs, self._states_of_piece, self.buckets[-1], self.dtype, self.device)

    def _states_of_piece(self, part: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Reported states of at most ``buckets[-1]`` configurations, padded to the next compiled size."""
        size = next(b for b in self.buckets if b >= len(part))
        pad = part.new_zeros(size - len(part), part.shape[1])
        with torch.no_grad():
            state, ok = (t[: len(part)] for t in self._compiled(torch.cat([part, pad]) if len(pad) else part))
        return self.beamline.reported(state, ok, part), ok
