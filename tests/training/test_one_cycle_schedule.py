"""The trainers' shared one-cycle schedule: a resumed run continues the learning-rate curve exactly."""

import torch

from training.classifier_common import one_cycle_schedule


def _opt():
    return torch.optim.AdamW([torch.nn.Parameter(torch.zeros(2))], lr=1e-3)


def test_a_resumed_schedule_continues_where_the_run_stopped():
    steps, epochs, stop = 7, 5, 2
    full_opt = _opt()
    full = one_cycle_schedule(full_opt, 1e-3, steps, epochs)
    lrs = []
    for _ in range(steps * epochs):
        lrs.append(full_opt.param_groups[0]["lr"])
        full_opt.step()
        full.step()
    resumed_opt = _opt()
    one_cycle_schedule(resumed_opt, 1e-3, steps, epochs, start_epoch=stop)
    assert resumed_opt.param_groups[0]["lr"] == lrs[stop * steps]
    # one-cycle: warm-up to the peak over the first 10 %, then anneal below the start
    assert max(lrs) == max(lrs[: int(0.1 * steps * epochs) + 2])
    assert abs(max(lrs) - 1e-3) < 1e-5 and lrs[-1] < lrs[0]
