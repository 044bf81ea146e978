"""Two saved SB3 models' parameters side by side: ``python -m studies.learned_schedules.model_diff A.zip B.zip``.

Prints how many of the policy's parameter tensors (``policy.pth`` in the zip) are equal bit for bit
and the largest absolute difference: the check behind "training is reproducible bit for bit" (README.md
beside this module, "Across machines").
"""

from __future__ import annotations

import argparse
import io
import zipfile
from pathlib import Path

__all__ = ["policy_tensors", "compare_models", "main"]


def policy_tensors(path: str | Path) -> dict:
    """The ``policy.pth`` state dict of a saved SB3 model, on the CPU."""
    import torch

    with zipfile.ZipFile(path) as z:
        return torch.load(io.BytesIO(z.read("policy.pth")), map_location="cpu", weights_only=True)


def compare_models(a: str | Path, b: str | Path) -> tuple[int, int, float]:
    """(tensors, tensors equal bit for bit, largest absolute difference) of two models of the same layout."""
    import torch

    ta, tb = policy_tensors(a), policy_tensors(b)
    if list(ta) != list(tb) or any(ta[k].shape != tb[k].shape for k in ta):
        raise ValueError(f"{a} and {b} hold policies of other layouts")
    equal = sum(bool(torch.equal(ta[k], tb[k])) for k in ta)
    largest = max(float((ta[k].double() - tb[k].double()).abs().max()) for k in ta)
    return len(ta), equal, largest


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.model_diff", description=__doc__.split("\n\n")[0])
    p.add_argument("a", type=Path)
    p.add_argument("b", type=Path)
    args = p.parse_args(argv)
    n, equal, largest = compare_models(args.a, args.b)
    print(f"{equal} of {n} parameter tensors equal bit for bit; largest absolute difference {largest:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
