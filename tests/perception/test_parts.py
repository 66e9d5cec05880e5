"""The body-part descriptor: head, shirt and trousers told apart where one shirt is not."""

import numpy as np

from chasecam.msgs import Frame
from chasecam.perception import ColourBlobDetector, parts
from chasecam.tracking import appearance

GRASS, RED, BLUE, BLACK = (50, 110, 60), (40, 30, 200), (190, 80, 30), (30, 30, 30)
WHITE, YELLOW, SKIN = (235, 235, 235), (40, 210, 230), (120, 150, 200)


def _person(img, x, y, head, shirt, trousers, w=16, h=24):
    """A standing person seen from a drone: shirt box at (x, y, w, h), head above, legs below."""
    hw = int(0.4 * w)
    img[y - 10 : y, x + (w - hw) // 2 : x + (w + hw) // 2] = head
    img[y : y + h, x : x + w] = shirt
    lw = int(0.8 * w)
    img[y + h : y + h + 24, x + (w - lw) // 2 : x + (w + lw) // 2] = trousers


def _scene(people):
    img = np.zeros((240, 320, 3), np.uint8)
    img[:] = GRASS
    for i, (head, trousers) in enumerate(people):
        _person(img, 40 + 90 * i, 80, head, RED, trousers)
    return ColourBlobDetector().detect(Frame(0.0, img, 0)).detections


def _rows(dets):
    d = np.array([x.descriptor for x in sorted(dets, key=lambda x: x.centre_px[0])])
    return appearance.descriptor_rows(d, len(d), d.shape[1])


def test_the_descriptor_layout_is_the_one_tracking_reads():
    assert parts.BINS == appearance.PART_BINS and len(parts.PARTS) == appearance.PART_COUNT
    assert appearance.n_parts(parts.DESC_DIM) == 3 and appearance.n_parts(8) == 1


def test_each_part_holds_its_own_colour():
    (d,) = _scene([(WHITE, BLUE)])
    head, shirt, legs = d.descriptor.reshape(3, parts.BINS)
    assert np.argmax(head) == parts.HUE_BINS + 2  # white: the bright grey bin
    assert np.argmax(shirt) in (0, parts.HUE_BINS - 1) and shirt.max() > 0.95  # red
    assert np.argmax(legs) == (105 * parts.HUE_BINS) // 180  # blue (OpenCV hue ~105)
    for p in (head, shirt, legs):
        assert abs(p.sum() - 1.0) < 1e-9


def test_two_people_in_the_same_shirt_are_apart_and_the_same_person_is_not():
    a, b, c = _rows(_scene([(WHITE, BLUE), (YELLOW, BLACK), (WHITE, BLUE)]))
    D = appearance.distance_matrix(np.array([a]), np.array([b, c]))[0]
    assert D[0] > 0.4  # two of three parts differ
    assert D[1] < 0.02  # the same clothes
    # the shirt alone (what the old descriptor saw) cannot tell them apart
    s = slice(parts.BINS, 2 * parts.BINS)
    shirt_only = appearance.distance_matrix(a[None, s], b[None, s])[0, 0]
    assert shirt_only < 0.02


def test_a_part_cut_by_the_image_edge_is_no_evidence():
    img = np.zeros((240, 320, 3), np.uint8)
    img[:] = GRASS
    _person(img, 60, 10, WHITE, RED, BLUE)
    img = np.ascontiguousarray(img[10:])  # the shirt's top at the image's edge: no head band
    (d,) = ColourBlobDetector().detect(Frame(0.0, img, 0)).detections
    head = d.descriptor[: parts.BINS]
    assert d.descriptor.shape == (parts.DESC_DIM,) and not head.any()
    row = appearance.descriptor_rows(d.descriptor[None], 1, parts.DESC_DIM)[0]
    other_head = _rows(_scene([(YELLOW, BLUE)]))[0]
    # shirt and trousers agree; the missing head does not count against it
    assert appearance.distance_matrix(row[None], other_head[None])[0, 0] < 0.02
