"""The processes of a training run under ``torchrun`` (DDP): one replica each, the first one in charge."""

from __future__ import annotations

from pathlib import Path

import torch

from signnav.fileio import write_json


class Replicas:
    """The processes of a DDP run (one when not under ``torchrun``): which is first, a barrier, and, at the
    end, a digest of each replica's weights (``RUN/replicas/``). Each one's share of the batches is
    :class:`~signnav.training.batches.EpisodeBatches`' ``replica``."""

    def __init__(self, rank: int, world: int) -> None:
        self.rank, self.world = rank, world

    @classmethod
    def start(cls) -> Replicas:
        import os

        world = int(os.environ.get("WORLD_SIZE", "1"))
        if world <= 1:
            return cls(0, 1)
        import torch.distributed as dist

        if not dist.is_initialized():
            dist.init_process_group("nccl" if torch.cuda.is_available() else "gloo")
        return cls(dist.get_rank(), world)

    @property
    def first(self) -> bool:
        return self.rank == 0

    def barrier(self) -> None:
        if self.world > 1:
            import torch.distributed as dist

            dist.barrier()

    def wrap(self, model: torch.nn.Module) -> torch.nn.Module:
        if self.world == 1:
            return model
        from torch.nn.parallel import DistributedDataParallel

        # A batch without any (or with only) visible hints leaves the hint CNN or the no-hint vector unused.
        return DistributedDataParallel(model, find_unused_parameters=True)

    def finish(self, out: Path, model: torch.nn.Module) -> None:
        if self.world == 1:
            return
        import hashlib

        digest = hashlib.sha256()
        for name, tensor in sorted(model.state_dict().items()):
            digest.update(name.encode())
            digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
        write_json(
            out / "replicas" / f"rank-{self.rank}.json", {"rank": self.rank, "sha256": digest.hexdigest()}
        )
        self.barrier()
