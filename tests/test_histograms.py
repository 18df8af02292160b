"""Histograms, conditional entropy and likelihood, Eq. (6)-(8), against hand-computed numbers."""

from __future__ import annotations

import numpy as np
import pytest

from imitrec.method.features import ANGLE, CATEGORY, LENGTH, NUMBER
from imitrec.method.histograms import (
    Quantisation,
    conditional_column,
    conditional_entropy,
    end_bin_labels,
    log_likelihood,
    smoothed_weights,
    unseen_as_outcomes,
    weighted_entropy,
)

Q = Quantisation(bin_length=0.02, bin_angle=10.0)


def entropy_of(start_bins, end_bins, query_bins):
    """H of the one-feature conditional end distribution, and whether the fallback was taken."""
    start = np.asarray(start_bins, dtype=float)[:, None]
    end = np.asarray(end_bins, dtype=float)[:, None]
    members, fallback = conditional_column(start, end, np.array([query_bins], dtype=float))
    return conditional_entropy(members, end_bin_labels(end))[0], bool(fallback[0])


# -------------------------------------------------------------- quantisation


def test_length_bins_are_centred_on_zero():
    values = np.array([0.0, 0.0099, -0.0099, 0.0101, -0.0101, 0.031, -0.031, 0.05])
    bins = Q.bins(values[:, None], np.array([LENGTH]))[:, 0]
    # bin k holds [(k - 1/2) w, (k + 1/2) w) with w = 2 cm
    np.testing.assert_array_equal(bins, [0, 0, 0, 1, -1, 2, -2, 3])


def test_angle_bins_are_centred_on_zero_and_wrap():
    degrees = np.array([0.0, 4.9, -4.9, 5.1, -5.1, 179.0, -179.0, 180.0, -180.0, 174.9, 360.0])
    bins = Q.bins(np.radians(degrees)[:, None], np.array([ANGLE]))[:, 0]
    # 36 bins of 10 deg; bin 0 = [-5, 5) deg; bin 35 = [-15, -5) deg; bin 18 = [175, 185)
    np.testing.assert_array_equal(bins, [0, 0, 0, 1, 35, 18, 18, 18, 18, 17, 0])


def test_categories_keep_their_code_and_numbers_bin_like_lengths():
    values = np.array([[2.0, 0.031, np.nan]])
    bins = Q.bins(values, np.array([CATEGORY, NUMBER, LENGTH]))
    np.testing.assert_array_equal(bins[0, :2], [2.0, 2.0])
    assert np.isnan(bins[0, 2])  # a missing value has no bin


def test_bin_widths_and_angle_bins():
    assert Quantisation(bin_angle=7.0).angle_bins == 51  # rounded to tile the circle
    np.testing.assert_allclose(
        Q.widths(np.array([LENGTH, ANGLE, CATEGORY, NUMBER])), [0.02, np.radians(10), 1.0, 0.02]
    )


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"bin_length": 0.0}, "bin_length must be a positive number"),
        ({"bin_length": float("nan")}, "bin_length must be a positive number"),
        ({"bin_angle": 0.0}, r"bin_angle must be in \(0, 360\]"),
        ({"bin_angle": 400.0}, r"bin_angle must be in \(0, 360\]"),
    ],
)
def test_bad_bin_widths(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Quantisation(**kwargs)


# ------------------------------------------------------------ Eq. (6)-(7)


def test_entropy_of_a_known_column():
    h, fallback = entropy_of([0, 0, 0], [0, 0, 1], 0)
    assert not fallback
    assert h == pytest.approx(-(2 / 3 * np.log(2 / 3) + 1 / 3 * np.log(1 / 3)))


def test_entropy_of_a_concentrated_column_is_zero():
    h, fallback = entropy_of([4, 4, 4, 4], [7, 7, 7, 7], 4)
    assert h == 0.0 and not fallback


def test_the_column_is_the_demonstrations_of_the_query_start_bin():
    # start bins 0, 0, 1, 1; ends 5, 6, 7, 7
    h0, _ = entropy_of([0, 0, 1, 1], [5, 6, 7, 7], 0)
    h1, _ = entropy_of([0, 0, 1, 1], [5, 6, 7, 7], 1)
    assert h0 == pytest.approx(np.log(2))
    assert h1 == 0.0


def test_fallback_when_no_demonstration_starts_in_the_query_bin():
    # the query's start bin 3 was seen by no demonstration: the end distribution over
    # all demonstrations, ends 5, 6, 7, 7 -> P = 1/4, 1/4, 1/2
    h, fallback = entropy_of([0, 0, 1, 1], [5, 6, 7, 7], 3)
    assert fallback
    assert h == pytest.approx(-(2 * 0.25 * np.log(0.25) + 0.5 * np.log(0.5)))
    # a missing query value falls back too
    h_nan, fallback_nan = entropy_of([0, 0, 1, 1], [5, 6, 7, 7], np.nan)
    assert fallback_nan and h_nan == pytest.approx(h)


def test_a_demonstration_missing_the_feature_is_left_out():
    # the third demonstration has no end value: neither in the column nor in the fallback
    h, _ = entropy_of([0, 0, 0], [5, 6, np.nan], 0)
    assert h == pytest.approx(np.log(2))
    h, fallback = entropy_of([0, 0, np.nan], [5, 5, 6], 9)
    assert fallback and h == 0.0
    h, _ = entropy_of([np.nan, np.nan], [1, 2], 0)
    assert np.isnan(h)  # nobody has the feature


def test_entropy_from_values_through_the_quantisation():
    # three demonstrations, one length feature: starts 0.0, 0.004, 0.061 m -> bins 0, 0, 3;
    # ends 0.101, 0.099, 0.2 m -> bins 5, 5, 10
    start = np.array([[0.0], [0.004], [0.061]])
    end = np.array([[0.101], [0.099], [0.2]])
    kinds = np.array([LENGTH])
    start_bins, end_bins = Q.bins(start, kinds), Q.bins(end, kinds)
    same = end_bin_labels(end_bins)
    for query, expected, fell_back in (
        (0.009, 0.0, False),  # bin 0: ends 5, 5
        (0.059, 0.0, False),  # bin 3: end 10
        (0.041, -(2 / 3 * np.log(2 / 3) + 1 / 3 * np.log(1 / 3)), True),  # bin 2: fallback
    ):
        members, fallback = conditional_column(start_bins, end_bins, Q.bins([[query]], kinds))
        assert conditional_entropy(members, same)[0, 0] == pytest.approx(expected)
        assert bool(fallback[0, 0]) is fell_back


def test_entropies_are_vectorised_over_features_and_queries():
    start = np.array([[0, 0], [0, 1], [1, 1]], dtype=float)
    end = np.array([[2, 2], [3, 2], [2, 2]], dtype=float)
    queries = np.array([[0, 1], [1, 0]], dtype=float)
    members, fallback = conditional_column(start, end, queries)
    assert members.shape == (2, 3, 2)
    h = conditional_entropy(members, end_bin_labels(end))
    # query [0, 1]: feature 0 column {0, 1} ends 2, 3 -> ln 2; feature 1 column {1, 2} ends 2, 2
    # query [1, 0]: feature 0 column {2} -> 0; feature 1 column {0} -> 0
    np.testing.assert_allclose(h, [[np.log(2), 0.0], [0.0, 0.0]], atol=1e-15)
    np.testing.assert_array_equal(fallback, [[False, False], [False, False]])


# ------------------------------------------------------------------- Eq. (8)


def test_log_likelihood_is_minus_the_sum_of_entropies():
    h = np.array([0.5, np.log(2), 0.0])
    assert log_likelihood(h) == pytest.approx(-(0.5 + np.log(2)))
    assert np.exp(log_likelihood(h)) == pytest.approx(np.prod(np.exp(-h)))
    np.testing.assert_allclose(log_likelihood(np.array([[1.0, 2.0], [0.0, 0.5]])), [-3.0, -0.5])


def test_unseen_as_outcomes_puts_every_feature_on_every_demonstration():
    """Feature 0 is seen in 2 of 6 demonstrations, which disagree; feature 1 in all 6,
    ending in 3 bins of 2.  Over the seen ones alone the sparse feature looks more
    certain (ln 2 < ln 3); with the unseen ends counted as ends of their own it is the
    less certain one, and feature 1 keeps its entropy."""
    nan = np.nan
    end_bins = np.array([[0, 0], [1, 0], [nan, 1], [nan, 1], [nan, 2], [nan, 2]], dtype=float)
    valid = ~np.isnan(end_bins)
    labels = end_bin_labels(end_bins)
    members = valid.copy()  # the fallback: the whole end distribution
    plain = weighted_entropy(smoothed_weights(members, valid, 0.0), labels)
    np.testing.assert_allclose(plain, [np.log(2), np.log(3)])
    support, fair_labels = unseen_as_outcomes(valid, labels)
    assert support.all()
    fair = weighted_entropy(smoothed_weights(support, support, 0.0), fair_labels)
    np.testing.assert_allclose(fair, [np.log(6), np.log(3)])
    assert fair[0] > fair[1] and plain[0] < plain[1]
    # unseen ends are unlike each other and unlike every seen end
    column = fair_labels[:, 0]
    assert len(set(column[2:])) == 4 and not set(column[2:]) & set(column[:2])
    np.testing.assert_array_equal(fair_labels[:, 1], labels[:, 1])


def test_end_bin_labels_say_which_ends_share_a_bin():
    """The labels are the relation "ends in the same bin" of every pair, per feature."""
    rng = np.random.default_rng(4)
    end_bins = rng.integers(-2, 3, (40, 7)).astype(float)
    end_bins[rng.random(end_bins.shape) < 0.2] = np.nan
    labels = end_bin_labels(end_bins)
    same = end_bins[:, None, :] == end_bins[None, :, :]
    np.testing.assert_array_equal(
        labels[:, None, :] == labels[None, :, :], same | np.eye(40, dtype=bool)[:, :, None]
    )
    assert not set(labels[:, 0]) & set(labels[:, 1])  # features never share a label
    assert labels.max() < labels.size


def test_weighted_entropy_is_the_product_with_the_pairwise_matrix_to_the_bit():
    """The bin sums are those of ``weights`` times the 0/1 matrix of ends in the same bin
    (what the method computed before, ``D^2 F`` numbers), bit for bit, with and without
    leading axes of scenes."""
    rng = np.random.default_rng(8)
    for d, f, lead in ((30, 5, ()), (200, 17, (3,)), (64, 2, (2, 2))):
        end_bins = rng.integers(0, 4, (d, f)).astype(float)
        end_bins[rng.random((d, f)) < 0.1] = np.nan
        valid = ~np.isnan(end_bins)
        weights = rng.random((*lead, d, f)) * valid
        weights /= weights.sum(axis=-2, keepdims=True)
        same = (end_bins[:, None, :] == end_bins[None, :, :]).astype(float)
        mass = np.einsum("...ei,dei->...di", weights, same)
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = np.where(weights > 0, weights * np.log(mass), 0.0)
        expected = -terms.sum(axis=-2)
        expected = np.where(expected < 1e-12, 0.0, expected)
        got = weighted_entropy(weights, end_bin_labels(end_bins))
        assert got.tobytes() == expected.tobytes()
