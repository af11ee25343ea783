"""Fitting several behaviour-cloning policies of one class at once.

The query gates fit auxiliary copies of the round policy every round (EnsembleDAgger's and
ThriftyDAgger's five bootstrap members, SafeDAgger's two cross-fitted learners). Fitted
one after another, each of these small networks spends most of a training step in
per-operator overhead; stacked, the K copies take one vmapped forward and backward pass
per step. The result is the same training as K calls to ``DiscretePolicy.fit``: each
member keeps its own initialisation seed, its own data and minibatch stream, and its own
AdamW state (AdamW is elementwise, and the loss is the sum of the members' mean losses,
so no gradient crosses members). The weights agree with the sequential fits to float
rounding (the fused AdamW kernel sums in another order). Only the MLP is stacked: five
members train 1.3-2.7x faster than one after another. The CNN's step is bound by its
dense layer's matrix products rather than by overhead: five vmapped members of the patch
formulation (``policies/cnn.py``) measured no faster than five plain fits (3.5 s against
3.4 s), so CNN members are fitted in turn.
"""
from __future__ import annotations

import copy
import time
from collections.abc import Sequence

import numpy as np
import torch
from torch import nn
from torch.func import functional_call, stack_module_state, vmap

from diseil_ros.policies.base import DiscretePolicy
from diseil_ros.policies.protocol import FitResult, Policy


def fit_stacked(members: Sequence[Policy], datasets: list[tuple[np.ndarray, np.ndarray]],
                seeds: list[int]) -> list[FitResult]:
    """Fit ``members[k]`` on ``datasets[k]`` from ``seeds[k]``, all K in one training loop;
    return their fit reports.

    Stackable members (the MLP) must share their class, shapes and config. Members are
    fitted one by one instead where their class is not ``stackable`` (the CNN, the
    diffusion policy) or their minibatch sizes differ (a dataset smaller than the batch).
    Under a step schedule (``steps_per_sample``) every member takes the steps of the largest
    dataset, since they train in one loop.
    """
    if not (len(members) == len(datasets) == len(seeds)):
        raise ValueError(f"need one dataset and one seed per member, got {len(members)} "
                         f"members, {len(datasets)} datasets, {len(seeds)} seeds")
    if not members:
        return []
    def one_by_one() -> list[FitResult]:
        return [m.fit(o, a, s) for m, (o, a), s in zip(members, datasets, seeds)]

    if len(members) == 1 or not members[0].stackable:
        return one_by_one()
    stack = [m for m in members if isinstance(m, DiscretePolicy)]
    if len(stack) != len(members):
        raise ValueError("only discrete policies are stackable")
    first = stack[0]
    for member in stack[1:]:
        if (type(member), member.obs_shape, member.n_actions, member.config) != (
                type(first), first.obs_shape, first.n_actions, first.config):
            raise ValueError("stacked members must share their class, shapes and config")
    batches = {first.batch_for(len(actions)) for _, actions in datasets}
    if len(batches) != 1:
        return one_by_one()
    start = time.perf_counter()
    tensors = [m.training_tensors(o, a) for m, (o, a) in zip(stack, datasets)]
    batch = batches.pop()
    nets, generators = zip(*(m.initialise(s) for m, s in zip(stack, seeds)))
    params, buffers = stack_module_state(list(nets))
    skeleton = copy.deepcopy(nets[0]).to("meta")
    skeleton.train()

    def logits(p: dict, b: dict, x: torch.Tensor) -> torch.Tensor:
        return functional_call(skeleton, (p, b), (x,))

    forward = vmap(logits)
    config = first.config
    optimizer = first.optimizer(list(params.values()))
    k = len(members)
    for _ in range(config.steps_for(max(len(x) for x, _ in tensors))):
        picks = [torch.randint(0, len(x), (batch,), generator=g).to(first.device)
                 for (x, _), g in zip(tensors, generators)]
        xb = torch.stack([x.index_select(0, i) for (x, _), i in zip(tensors, picks)])
        yb = torch.stack([y.index_select(0, i) for (_, y), i in zip(tensors, picks)])
        optimizer.zero_grad(set_to_none=True)
        out = forward(params, buffers, xb)
        per_member = nn.functional.cross_entropy(out.reshape(k * batch, -1), yb.reshape(-1),
                                                 reduction="none").reshape(k, batch).mean(dim=1)
        per_member.sum().backward()
        optimizer.step()
    reports: list[FitResult] = []
    for index, (member, net, (obs, acts)) in enumerate(zip(stack, nets, datasets)):
        with torch.no_grad():
            net.load_state_dict({name: value[index].detach().clone()
                                 for name, value in {**params, **buffers}.items()})
        reports.append(member.finish(net, obs, acts, start))
    return reports
