import pytest
import torch

from sgv3d_det.data.targets import seg_labels_at_stride, truth_foreground_at_stride
from sgv3d_det.model.bsm import BSM, foreground_mask


def test_shapes_and_mask_rule_on_the_foreground_probability():
    torch.manual_seed(0)
    bsm = BSM(16, num_classes=7, fg_threshold=0.55)
    out = bsm(torch.randn(2, 16, 5, 6))
    assert out.features.shape == (2, 16, 5, 6) and out.seg_logits.shape == (2, 7, 5, 6)
    assert out.fg_mask.shape == (2, 1, 5, 6) and out.coarse_logits is None
    # Eq. 7 as the official code: keep a pixel when 1 - P(background) > T_fg.
    probs = torch.tensor([[0.01, 0.01, 0.01, 0.94, 0.01, 0.01, 0.01],  # confident truck
                          [0.94, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01],  # confident background
                          [0.05, 0.40, 0.24, 0.15, 0.08, 0.04, 0.04],  # vehicle split over car / van / truck
                          [0.50, 0.20, 0.10, 0.05, 0.05, 0.05, 0.05]])  # 1 - P(bg) = 0.50 < 0.55
    logits = probs.log().T[None, :, None, :]  # (1, 7, 1, 4)
    assert bsm.foreground(logits).flatten().tolist() == [1.0, 0.0, 1.0, 0.0]


def test_a_20_percent_foreground_cell_is_labelled_foreground_and_opens_the_gate():
    # One 16x16 cell with 20 % pedestrian pixels (51 of 256), one cell of pure background.
    semantic = torch.zeros(1, 16, 32, dtype=torch.long)
    semantic[0, :3, :16] = 5
    semantic[0, 3, :3] = 5
    assert (semantic[0, :, :16] == 5).float().mean().item() == pytest.approx(0.2, abs=0.005)
    labels = seg_labels_at_stride(semantic, 16, 7)
    assert labels.tolist() == [[[5, 0]]]
    # A segmentation branch that predicts its labels gates the lift exactly where they are
    # foreground: label = gate, in training and at inference.
    logits = 10.0 * torch.nn.functional.one_hot(labels, 7).permute(0, 3, 1, 2).float()
    gate = foreground_mask(logits, 0.55)
    assert gate[:, 0].long().tolist() == (labels > 0).long().tolist()


def test_the_gate_is_the_prediction_in_training_and_inference():
    torch.manual_seed(0)
    bsm = BSM(8)
    bsm.count_supervised_step()
    context = torch.randn(1, 8, 4, 4)
    with torch.no_grad():
        train_out = bsm.train()(context)
        eval_out = bsm.eval()(context)
    assert torch.equal(train_out.fg_mask, eval_out.fg_mask)
    assert torch.equal(train_out.fg_mask, bsm.foreground(train_out.seg_logits))


def test_background_features_are_suppressed():
    torch.manual_seed(0)
    bsm = BSM(8)
    bsm.count_supervised_step()
    with torch.no_grad():
        bsm.seg_branch[-1].bias.copy_(torch.tensor([10.0, 0, 0, 0, 0, 0, 0]))  # everything background
    out = bsm(torch.randn(1, 8, 4, 4))
    assert out.fg_mask.sum() == 0 and out.features.abs().sum() == 0


def test_untrained_segmentation_branch_passes_features_in_training_and_warns_at_inference():
    bsm = BSM(8)
    with torch.no_grad():
        bsm.seg_branch[-1].bias.copy_(torch.tensor([10.0, 0, 0, 0, 0, 0, 0]))
    assert bsm.train()(torch.randn(1, 8, 4, 4)).fg_mask.min() == 1  # same rule in training ...
    with pytest.warns(UserWarning, match="never trained on instance masks"):
        out = bsm.eval()(torch.randn(1, 8, 4, 4))  # ... and at inference, with a warning
    assert out.fg_mask.min() == 1
    bsm.count_supervised_step()
    assert bsm(torch.randn(1, 8, 4, 4)).fg_mask.sum() == 0



def test_trained_state_travels_with_the_state_dict():
    trained, fresh = BSM(8), BSM(8)
    with torch.no_grad():  # a segmentation branch that calls every pixel background
        trained.seg_branch[-1].bias.copy_(torch.tensor([10.0, 0, 0, 0, 0, 0, 0]))
    trained.count_supervised_step()
    fresh.load_state_dict(trained.state_dict())
    assert fresh.segmentation_trained and fresh(torch.randn(1, 8, 4, 4)).fg_mask.sum() == 0
    fresh.load_state_dict(BSM(8).state_dict())  # and back to an untrained branch
    assert not fresh.segmentation_trained and fresh(torch.randn(1, 8, 4, 4)).fg_mask.min() == 1

def test_two_scale_head_gives_a_coarse_prediction_at_the_fine_size():
    bsm = BSM(8, coarse_head=True)
    out = bsm(torch.randn(2, 8, 5, 7))
    assert out.coarse_logits.shape == out.seg_logits.shape == (2, 7, 5, 7)


def test_teacher_forced_ablation_rule_labels_at_25_percent_and_opens_the_gate_on_truth_in_training():
    # The earlier rule, kept for the benchmark's ablation: the 20 % cell is labelled
    # background (below 25 %), a 25 % cell foreground, and the truth opens the gate in training.
    semantic = torch.zeros(1, 16, 32, dtype=torch.long)
    semantic[0, :3, :16] = 5
    semantic[0, 3, :3] = 5  # 51 of 256 pixels: 20 %
    semantic[0, :4, 16:] = 1  # 64 of 256 pixels: 25 %
    assert seg_labels_at_stride(semantic, 16, 7, min_fg_fraction=0.25).tolist() == [[[0, 1]]]
    truth = truth_foreground_at_stride(semantic, 16)
    assert truth.tolist() == [[[[1.0, 1.0]]]]
    torch.manual_seed(0)
    bsm = BSM(8, teacher_forced=True)
    bsm.count_supervised_step()
    with torch.no_grad():
        bsm.seg_branch[-1].bias.copy_(torch.tensor([10.0, 0, 0, 0, 0, 0, 0]))  # predicts background
        forced = bsm.train()(torch.randn(1, 8, 1, 2), truth)
        plain = bsm.eval()(torch.randn(1, 8, 1, 2))
    assert forced.fg_mask.tolist() == [[[[1.0, 1.0]]]] and plain.fg_mask.sum() == 0
