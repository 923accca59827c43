"""A pair path computed in chunks of the batch, recomputed in the backward pass.

The sensor actor's pair path (:class:`~itdt_rl.modules.set_actors.PerUAVScoreActor`)
holds ``[batch, R, N, cells]`` tensors: at batch 256, R=40, N=5 and 32 cells, 6.5 MB
each, several of them saved for the backward pass. (The pooled critic's differentiated
paths hold R pairs per batch entry; its R x N pairs are built without a graph.)
:func:`chunked` runs such a path on slices of the batch; where a gradient is needed,
each slice goes through :func:`torch.utils.checkpoint.checkpoint`, which keeps only the
slice's inputs and recomputes its intermediates in the backward pass. The value and the
gradients are those of the whole batch at once, to rounding; the peak memory of the
path falls about ``chunks``-fold, its time rises (a second forward of each slice, and a
Python call per slice: ``benchmarks/update_cost.py`` measures it at the defaults).
"""
from __future__ import annotations

from collections.abc import Callable

import torch
from torch import Tensor
from torch.utils.checkpoint import checkpoint


def chunked(fn: Callable[..., Tensor | tuple[Tensor, ...]], *inputs: Tensor,
            chunks: int = 1) -> Tensor | tuple[Tensor, ...]:
    """``fn(*inputs)``, computed on ``chunks`` slices of the leading (batch) dimension.

    Inputs whose leading size is 1 are broadcast and passed whole to every slice; the
    others must share one leading size. ``fn`` must treat the batch entries
    independently (every network over pairs does), and read its weights from modules
    that still hold them when the backward pass recomputes it (a function called
    inside a ``functional_call`` of other weights would recompute with the module's
    own). Its output, a tensor or a tuple of
    tensors, is concatenated along the leading dimension. With ``chunks=1``, or a batch
    smaller than ``chunks``, it is a plain call.

    Examples:
        >>> w = torch.rand(3, 4, requires_grad=True)
        >>> x = torch.rand(10, 2, 3)
        >>> f = lambda x: torch.relu(x @ w)
        >>> out = chunked(f, x, chunks=4)
        >>> torch.allclose(out, f(x))
        True
        >>> out.sum().backward()
        >>> g = w.grad.clone(); w.grad = None
        >>> f(x).sum().backward()
        >>> torch.allclose(g, w.grad)
        True
    """
    if isinstance(chunks, bool) or not isinstance(chunks, int) or chunks < 1:
        raise ValueError(f"chunks must be a positive integer, got {chunks!r}")
    sizes = {x.shape[0] for x in inputs if x.dim() and x.shape[0] != 1}
    if len(sizes) > 1:
        raise ValueError(f"chunked inputs must share their leading size (or have 1), got "
                         f"{[tuple(x.shape) for x in inputs]}")
    batch = sizes.pop() if sizes else 1
    if chunks == 1 or batch < chunks:
        return fn(*inputs)
    bounds = torch.linspace(0, batch, chunks + 1).round().long().tolist()
    recompute = torch.is_grad_enabled()
    outputs = []
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        piece = [x[lo:hi] if x.dim() and x.shape[0] == batch else x for x in inputs]
        if recompute:
            outputs.append(checkpoint(fn, *piece, use_reentrant=False))
        else:
            outputs.append(fn(*piece))
    if isinstance(outputs[0], tuple):
        return tuple(torch.cat(parts) for parts in zip(*outputs))
    return torch.cat(outputs)
