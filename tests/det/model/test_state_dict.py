import pytest
import torch
from torch import nn

from sgv3d_det.model.state_dict import load_strict, mismatch


def test_mismatch_names_missing_unexpected_and_shapes():
    own = {"a": torch.zeros(2), "b": torch.zeros(3), "bn.num_batches_tracked": torch.zeros(())}
    assert mismatch(own, dict(own)) is None
    theirs = {"a": torch.zeros(4), "c": torch.zeros(1)}
    assert mismatch(own, theirs) == ("2 missing ['b', 'bn.num_batches_tracked'], 1 unexpected ['c'], "
                                     "1 of another shape ['a']")
    assert mismatch(own, {"a": torch.zeros(2), "b": torch.zeros(3)}, ("num_batches_tracked",)) is None


def test_load_strict_raises_the_given_error():
    class Refused(ValueError):
        pass

    module = nn.Linear(2, 3)
    with pytest.raises(Refused, match="file.pth does not fit: 1 missing"):
        load_strict(module, {"weight": torch.zeros(3, 2)}, "file.pth does not fit", Refused)
    load_strict(module, {"weight": torch.ones(3, 2), "bias": torch.ones(3)}, "x")
    assert module.weight.sum() == 6
