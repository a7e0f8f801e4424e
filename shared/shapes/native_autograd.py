"""The native field and flow as torch autograd functions, so that Log* can backpropagate through
Exp* with O(n) memory: the backward pass is the C adjoint kernel, not a stored n² graph.

Imported lazily (it imports torch) by ``NativeBackend.field_torch``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from shared.shapes import native


class _NativeField(torch.autograd.Function):
    """(q, p) (n, 3) CPU float tensors -> (v, f) (n, 3); first derivatives only."""

    @staticmethod
    def forward(ctx: Any, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
        qn, pn = q.detach().cpu().numpy(), p.detach().cpu().numpy()
        v, f = native.field(qn, pn, sigma)
        ctx.save_for_backward(q, p)
        ctx.sigma = sigma
        return torch.from_numpy(v), torch.from_numpy(f)

    @staticmethod
    def backward(ctx: Any, grad_v: torch.Tensor | None, grad_f: torch.Tensor | None) -> Any:
        q, p = ctx.saved_tensors
        qn = q.detach().numpy()
        zeros = np.zeros_like(qn)
        gv = zeros if grad_v is None else grad_v.detach().numpy()
        gf = zeros if grad_f is None else grad_f.detach().numpy()
        gq, gp = native.field_adjoint(qn, p.detach().numpy(), gv, gf, ctx.sigma)
        return torch.from_numpy(gq), torch.from_numpy(gp), None


def native_field(q: torch.Tensor, p: torch.Tensor, sigma: float) -> tuple[Any, Any]:
    """(v, f) of the geodesic field at (q, p), differentiable through the C adjoint."""
    return _NativeField.apply(q, p, sigma)


class _NativeFlow(torch.autograd.Function):
    """(x (m, 3), q, p (n, 3)) CPU float tensors -> u (m, 3); first derivatives only."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
        xn, qn, pn = (t.detach().cpu().numpy() for t in (x, q, p))
        ctx.save_for_backward(x, q, p)
        ctx.sigma = sigma
        return torch.from_numpy(native.flow(xn, qn, pn, sigma))

    @staticmethod
    def backward(ctx: Any, grad_u: torch.Tensor) -> Any:
        x, q, p = ctx.saved_tensors
        gx, gq, gp = native.flow_adjoint(
            x.detach().numpy(),
            q.detach().numpy(),
            p.detach().numpy(),
            grad_u.detach().numpy(),
            ctx.sigma,
        )
        return torch.from_numpy(gx), torch.from_numpy(gq), torch.from_numpy(gp), None


def native_flow(x: torch.Tensor, q: torch.Tensor, p: torch.Tensor, sigma: float) -> Any:
    """u of the flow at passive points x, differentiable through the C adjoint."""
    return _NativeFlow.apply(x, q, p, sigma)
