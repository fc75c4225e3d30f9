"""One check shared by the training tests: a seed fixes the weights, another seed changes them."""

import torch


def assert_seed_decides_weights(same_a, same_b, other):
    """Every parameter of two same-seed networks is identical, and differs for another seed."""
    for p, q, r in zip(same_a.parameters(), same_b.parameters(), other.parameters(), strict=True):
        assert torch.equal(p, q)
        assert not torch.equal(p, r)
