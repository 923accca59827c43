"""Compiled forwards where no gradient is taken (``train.compile``).

An update spends about a third of its time in forwards that need no gradient: the target
actors and target critics of the critic's target, and each actor loss's forward of the
other group's actor. On CPU these are chains of elementwise operations over the R x N
pair tensors (``[batch, R, N, cells]``), each a pass through memory; ``torch.compile``
(inductor) fuses them into one loop. The differentiated forwards and the backward
passes are most of an update, and inductor's kernels for the differentiated forwards
are slower than eager PyTorch's on the CPU, so those stay eager:
:func:`compile_inference` swaps a module's forward for one that runs the compiled copy
only when nothing asks for a gradient. ``benchmarks/compile_speed.py`` and
``benchmarks/update_cost.py`` measure the gain (docs/learning.md, "Levers on the cost of
an update, measured").

The compiled copy computes the same function; its floats may differ from eager's in the
last bits (fused kernels sum in another order), so a run with ``train.compile=true`` is
not bit-identical to one without. The first call at each input shape compiles (tens of
seconds on a fresh machine; inductor caches the code on disk, seconds after that).
"""
from __future__ import annotations

import types
from collections.abc import Iterable

import torch
from torch import nn

#: Compiled graphs per module before torch falls back to eager (shapes x parameter sets:
#: the update's batch, the collector's and the evaluation's, online and target weights).
CACHE_SIZE_LIMIT = 32


def _needs_grad(module: nn.Module, args: tuple, kwargs: dict) -> bool:
    if not torch.is_grad_enabled():
        return False
    tensors = [*args, *kwargs.values()]
    return any(t.requires_grad for t in tensors if isinstance(t, torch.Tensor)) or any(
        p.requires_grad for p in module.parameters())


def _dispatching_forward(self: nn.Module, *args, **kwargs):
    """The module's own forward when a gradient is needed, its compiled copy otherwise."""
    eager = type(self).forward.__get__(self)
    if _needs_grad(self, args, kwargs):
        return eager(*args, **kwargs)
    # compiled for this very object: a deepcopy gets its own (the id is copied as a value)
    if self.__dict__.get("_compiled_for") != id(self):
        self.__dict__["_compiled_forward"] = torch.compile(eager, dynamic=False)
        self.__dict__["_compiled_for"] = id(self)
    return self.__dict__["_compiled_forward"](*args, **kwargs)


def compile_inference(module: nn.Module) -> nn.Module:
    """Makes ``module`` run a ``torch.compile``d forward whenever no gradient is needed.

    The module keeps its class, parameters and state-dict names; calls that need a
    gradient (grad mode on and an input or a parameter that requires one) run the eager
    forward. Returns the module.

    Examples:
        >>> net = compile_inference(nn.Sequential(nn.Linear(3, 4), nn.ReLU()))
        >>> x = torch.rand(2, 3)
        >>> with torch.no_grad():                    # compiled
        ...     fast = net(x)
        >>> torch.allclose(fast, net(x), atol=1e-6)  # eager (the weights need a gradient)
        True
        >>> list(dict(net.named_parameters()))
        ['0.weight', '0.bias']
    """
    swapped = module.__dict__.get("forward")
    if isinstance(swapped, types.MethodType) and swapped.__func__ is _dispatching_forward:
        return module  # already swapped
    torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit,
                                                 CACHE_SIZE_LIMIT)
    module.forward = types.MethodType(_dispatching_forward, module)
    return module


def compile_networks(modules: Iterable[nn.Module]) -> list[nn.Module]:
    """:func:`compile_inference` on each module; the list of them.

    Examples:
        >>> nets = compile_networks([nn.Linear(2, 2), nn.Linear(2, 1)])
        >>> len(nets)
        2
    """
    return [compile_inference(m) for m in modules]
