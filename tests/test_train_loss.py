"""The paper's loss on hand-made features (known answers), pair labels and pair drawing."""

import math

import pytest
import torch

from clipft.train.data import TaskFrames, sample_pairs, split_by_episode
from clipft.train.loss import feature_difference_loss, in_batch_loss, pair_targets


def test_pair_targets_follow_the_paper():
    y1 = torch.tensor([-0.3, -0.1, -0.2])
    y2 = torch.tensor([-0.1, -0.3, -0.2])
    # y2 > y1: T* = [T1, T2] (target 0); otherwise (including ties) [T2, T1] (target 1)
    assert pair_targets(y1, y2).tolist() == [0, 1, 1]


def hand_made(direction_of_t1: torch.Tensor, difference: torch.Tensor):
    features1 = torch.zeros(1, 2)
    features2 = difference.view(1, 2)
    texts = torch.stack([direction_of_t1, -direction_of_t1]).view(1, 2, 2)
    return features1, features2, texts


def test_loss_known_answer():
    # h2 - h1 points exactly at g(T1), y2 > y1: logits [[s, -s], [-s, s]] -> loss = log(1 + e^{-2s})
    scale = torch.tensor(2.0)
    features1, features2, texts = hand_made(torch.tensor([1.0, 0.0]), torch.tensor([3.0, 0.0]))
    loss = feature_difference_loss(features1, features2, texts, torch.tensor([0]), scale)
    assert float(loss) == pytest.approx(math.log(1 + math.exp(-4)), rel=1e-5)
    # the same pair labelled the other way (y2 < y1) is maximally wrong: log(1 + e^{2s})
    loss = feature_difference_loss(features1, features2, texts, torch.tensor([1]), scale)
    assert float(loss) == pytest.approx(math.log(1 + math.exp(4)), rel=1e-5)


def test_loss_of_orthogonal_difference_is_log_two():
    features1, features2, texts = hand_made(torch.tensor([1.0, 0.0]), torch.tensor([0.0, 2.0]))
    loss = feature_difference_loss(features1, features2, texts, torch.tensor([0]), torch.tensor(50.0))
    assert float(loss) == pytest.approx(math.log(2))


def test_loss_gradient_moves_the_difference_towards_the_right_text():
    features2 = torch.tensor([[0.2, 1.0]], requires_grad=True)
    texts = torch.tensor([[[1.0, 0.0], [-1.0, 0.0]]])
    loss = feature_difference_loss(torch.zeros(1, 2), features2, texts, torch.tensor([0]), torch.tensor(5.0))
    loss.backward()
    assert features2.grad[0, 0] < 0  # descending increases the x component (towards g(T1))


def test_in_batch_loss_known_answer():
    texts = torch.tensor([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])  # three prompts of two tasks
    difference = torch.tensor([[2.0, 0.0]])
    loss = in_batch_loss(torch.zeros(1, 2), difference, texts, torch.tensor([0]), torch.tensor([1]), torch.tensor(1.0))
    # rows h2-h1 -> [1, -1, 0], h1-h2 -> [-1, 1, 0]; each row's target has logit 1
    expected = -math.log(math.e / (math.e + math.exp(-1) + 1))
    assert float(loss) == pytest.approx(expected)


def frames(episodes, y=None):
    count = len(episodes)
    return TaskFrames(
        name="t",
        t1="a",
        t2="b",
        images=torch.zeros(count, 3, 4, 4, dtype=torch.uint8),
        y=torch.tensor(y if y is not None else [float(index) for index in range(count)], dtype=torch.float64),
        episodes=torch.tensor(episodes),
    )


def test_accuracy_by_gap_bins_pairs_by_their_distance_change():
    from clipft.eval.text_accuracy import accuracy_by_gap

    correct = torch.tensor([True, False, True, True, False, True])
    gap = torch.tensor([0.001, 0.004, 0.007, 0.03, 0.03, 0.2])  # m
    assert accuracy_by_gap(correct, gap) == {
        "< 0.5 cm": [0.5, 2],
        "0.5-1 cm": [1.0, 1],
        "1-2 cm": [None, 0],
        "2-5 cm": [0.5, 2],
        ">= 5 cm": [1.0, 1],
    }


def test_split_is_by_episode():
    task = frames([0] * 5 + [1] * 5 + [2] * 5 + [3] * 5 + [4] * 5)
    train, validation = split_by_episode(task, 0.4, torch.Generator().manual_seed(0))
    assert set(train.episodes.tolist()).isdisjoint(validation.episodes.tolist())
    assert len(set(validation.episodes.tolist())) == 2 and len(train) + len(validation) == 25


def test_pairs_are_distinct_frames_of_one_task_and_respect_the_margin():
    tasks = [frames([0, 0, 1, 1], [0.0, 0.001, 0.5, 0.9]), frames([0, 1, 2], [0.0, 0.2, 0.4])]
    task_index, first, second = sample_pairs(tasks, 500, torch.Generator().manual_seed(1), margin=0.01)
    assert set(task_index.tolist()) == {0, 1}
    assert bool((first != second).all())
    for t, a, b in zip(task_index.tolist(), first.tolist(), second.tolist(), strict=True):
        assert a < len(tasks[t]) and b < len(tasks[t])
        assert abs(float(tasks[t].y[a] - tasks[t].y[b])) >= 0.01


def test_augmentation_moves_both_images_of_a_pair_alike():
    from clipft.train.batches import augment_pairs

    generator = torch.Generator().manual_seed(0)
    base = torch.arange(3 * 8 * 8, dtype=torch.int64).view(1, 3, 8, 8).remainder(200).to(torch.uint8)
    images = base.repeat(8, 1, 1, 1)  # 4 pairs of identical images
    images[4:] += 10  # second images: the same picture, brighter by a constant
    out = augment_pairs(images, generator, shift=2, brightness=0.0)
    padded = torch.nn.functional.pad(base.float(), (2, 2, 2, 2), mode="replicate")[0].to(torch.uint8)
    crops = {(dy, dx): padded[:, dy : dy + 8, dx : dx + 8] for dy in range(5) for dx in range(5)}
    offsets = []
    for row in range(4):
        match = [key for key, crop in crops.items() if torch.equal(out[row], crop)]
        assert len(match) == 1, "each image is the picture shifted by one offset within +-2 pixels"
        offsets.append(match[0])
        assert torch.equal(out[4 + row], crops[match[0]] + 10), "the pair's second image got the same shift"
    assert len(set(offsets)) > 1, "offsets are random across pairs"
    flat = torch.full((4, 3, 8, 8), 100, dtype=torch.uint8)
    out = augment_pairs(flat, generator, shift=0, brightness=0.2)
    assert torch.equal(out[:2], out[2:]), "one brightness factor per pair"
    assert 80 <= out.min() and out.max() <= 120
    assert torch.equal(augment_pairs(flat, generator, 0, 0.0), flat)


def test_frame_groups_train_on_every_pair_inside_each_group():
    from clipft.train.batches import draw_batch

    def task(offset, count=12):  # each frame's picture encodes its y, so pairs can be traced back to frames
        y = [offset + index / 100 for index in range(count)]
        images = torch.tensor([50 + int(round(100 * value)) for value in y], dtype=torch.uint8).view(-1, 1, 1, 1)
        return TaskFrames(
            "t",
            "a",
            "b",
            images.expand(count, 3, 4, 4).clone(),
            torch.tensor(y, dtype=torch.float64),
            torch.zeros(count, dtype=torch.int64),
        )

    tasks = [task(0.0), task(1.0)]
    mean, std = torch.zeros(3, 1, 1), torch.full((3, 1, 1), 1 / 255)  # normalised = the raw pixel values
    batch = draw_batch(tasks, 8, torch.Generator().manual_seed(0), 0.0, mean, std, group_size=4)
    assert batch.images.shape[0] == 16, "the same 2 x pairs_per_step frames are encoded as without groups"
    assert len(batch.y1) == 4 * 6, "4 groups of 4 frames give 4 x 6 pairs"
    pictures = (batch.images[:, 0, 0, 0].double().round() - 50) / 100
    group = torch.arange(16) // 4
    assert bool((group[batch.first] == group[batch.second]).all()), "a pair never spans two groups"
    torch.testing.assert_close(pictures[batch.first], batch.y1, atol=1e-6, rtol=0)
    torch.testing.assert_close(pictures[batch.second], batch.y2, atol=1e-6, rtol=0)
    for number in range(4):
        frames_y = pictures[group == number]
        assert len(set(frames_y.tolist())) == 4, "a group's frames are distinct"
        assert len(set(frames_y.floor().tolist())) == 1, "a group's frames are of one task"
    assert bool((batch.task_index == batch.y1.floor().long()).all()), "each pair carries its group's task"
    margin = draw_batch(tasks, 8, torch.Generator().manual_seed(0), 0.035, mean, std, group_size=4)
    assert 0 < len(margin.y1) < 24 and bool(((margin.y2 - margin.y1).abs() >= 0.035).all())
    with pytest.raises(Exception, match="fewer than data.group_size"):
        draw_batch(tasks, 8, torch.Generator().manual_seed(0), 0.0, mean, std, group_size=16)
    # augmentation: every frame of a group gets its group's brightness factor
    bright = draw_batch(tasks, 8, torch.Generator().manual_seed(0), 0.0, mean, std, 0, 0.5, group_size=4)
    factor = bright.images[:, 0, 0, 0] / batch.images[:, 0, 0, 0]
    spread = [float(factor[group == number].max() - factor[group == number].min()) for number in range(4)]
    assert max(spread) < 0.02 and float(factor.max() - factor.min()) > 0.05, (
        "one factor per group, random across groups"
    )
