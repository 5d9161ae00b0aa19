"""Start a narrower fast net where a wider one was: refit its output layer by least squares.

``FastNet.adopt`` narrows a model's per-cell MLP by keeping its strongest hidden units, but the
units it drops still carried part of the delta: the shipped model narrowed from 64 to 60 units had
1.5x its L1 to the target. With the kept units' activations fixed, the output layer that best
reproduces the wide model's delta is a linear least-squares problem (ridge-regularised normal
equations over the pixels of a few inputs; no targets needed), solved here in float64.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from typing import cast

import torch
from torch import nn

from .arch import FastNet, data_channels


def refit_output(reference: FastNet, model: FastNet, inputs: Iterable[torch.Tensor], ridge: float = 1e-4) -> None:
    """Set ``model.out`` (weights and bias) so that ``model``'s delta matches ``reference``'s on
    ``inputs`` (NCHW, ``model``'s channels; ``reference`` sees its own first channels). Both are fast
    nets; channels the reference lacks (e.g. the splat code) get a delta of zero."""
    seen: dict[str, torch.Tensor] = {}
    hooks = [
        reference.out.register_forward_hook(lambda _m, _i, o: seen.__setitem__("delta", o)),
        model.out.register_forward_hook(lambda _m, i, _o: seen.__setitem__("h", i[0])),
    ]
    n_in, c, c_ref = model.out.in_channels, model.in_ch, reference.in_ch
    ata = torch.zeros(n_in + 1, n_in + 1, dtype=torch.float64)
    atb = torch.zeros(n_in + 1, model.out.out_channels, dtype=torch.float64)
    try:
        with torch.no_grad():
            for x in inputs:
                # the code too if its filter reads it; the filter comes after .out, so any distance does
                reference(x[:, : max(c_ref, data_channels(reference))], 1.0)
                model(x, 1.0)
                h = seen["h"].permute(0, 2, 3, 1).reshape(-1, n_in).double()
                a = torch.cat([h, torch.ones(len(h), 1, dtype=h.dtype)], 1)
                d = seen["delta"].permute(0, 2, 3, 1).reshape(len(h), 16, c_ref).double()  # DCR: (cell pixel, channel)
                b = torch.cat([d, d.new_zeros(len(h), 16, c - c_ref)], 2).reshape(len(h), 16 * c)
                ata += a.T @ a
                atb += a.T @ b
            reg = ridge * ata.diagonal().mean() * torch.eye(len(ata), dtype=ata.dtype)
            w = torch.linalg.solve(ata + reg, atb).T.float()  # (16 c, hidden + 1)
            model.out.weight.copy_(w[:, :-1, None, None])
            cast(torch.Tensor, model.out.bias).copy_(w[:, -1])  # made with bias=True
    finally:
        for hook in hooks:
            hook.remove()


def wider_reference(path: str | os.PathLike, model: nn.Module, arch: str) -> FastNet | None:
    """The model of ``path`` in its own design when its per-cell MLP is wider than ``model``'s (so
    that ``FastNet.adopt`` dropped units and ``refit_output`` is worth running), else None."""
    from .arch import build
    from .checkpoint import design_of, init_weights

    if arch != "fast" or not isinstance(model, FastNet):
        return None
    reference = cast(FastNet, build(arch, **design_of(path, arch)))
    if reference.mix.out_channels <= model.mix.out_channels:
        return None
    init_weights(path, reference, arch)
    return reference.eval()
