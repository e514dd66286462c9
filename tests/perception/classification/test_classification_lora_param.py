import pytest
import torch
from torch import nn

from perception.classification.clip_adapter import LORA_TARGETS, add_lora, merge_lora


class Block(nn.Module):
    """Shaped like an open_clip ResidualAttentionBlock: attn (MHA) + mlp.c_fc/c_proj."""

    def __init__(self, d=16):
        super().__init__()
        self.attn = nn.MultiheadAttention(d, 2, batch_first=True)
        self.mlp = nn.Sequential()
        self.mlp.add_module("c_fc", nn.Linear(d, 32))
        self.mlp.add_module("gelu", nn.GELU())
        self.mlp.add_module("c_proj", nn.Linear(32, d))

    def forward(self, x):
        x = x + self.attn(x, x, x, need_weights=False)[0]
        return x + self.mlp(x)


def test_lora_on_mha_out_proj_is_used_trained_and_merged():
    torch.manual_seed(0)
    m = Block()
    x = torch.rand(2, 5, 16)
    before = m(x).detach()
    params = add_lora(m, LORA_TARGETS, r=4, alpha=16)
    assert len(params) == 4  # A and B for attn.out_proj and mlp.c_proj
    assert all(not p.requires_grad for n, p in m.named_parameters() if "lora" not in n)
    torch.testing.assert_close(m(x), before)  # B starts at zero
    opt = torch.optim.SGD(params, lr=0.5)
    for _ in range(3):
        loss = m(x).pow(2).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()
    adapted = m(x).detach()
    # MultiheadAttention reads out_proj.weight directly: the update must reach the forward pass.
    assert (adapted - before).abs().max() > 1e-3
    assert params[0].grad is not None and params[0].grad.abs().sum() > 0
    merge_lora(m)
    assert not any("lora" in n for n, _ in m.named_parameters())
    torch.testing.assert_close(m(x), adapted, atol=1e-5, rtol=1e-5)


def test_no_matching_target_is_an_error():
    with pytest.raises(ValueError, match="no Linear layer matches"):
        add_lora(nn.Sequential(nn.Conv2d(3, 3, 1)), LORA_TARGETS)
