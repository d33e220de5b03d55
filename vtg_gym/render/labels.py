"""Per-pixel semantic classes of a camera frame: training targets the simulator gives for free.

A frame's ``surface`` already says what the ground is (lot, road, sidewalk, marking) and where the sky
and the 3D objects are; with the PyBullet body drawn at each pixel, the objects that are road users
(the traffic's vehicles and pedestrians) get their own classes. A learner can predict these labels
from the image beside its plan (``agents.train --semantic-weight``) to learn to find the walkers and
vehicles it must brake for, a far stronger signal than the plan's 66 numbers.

    image, labels = world.render_labelled(weather)   # labels: uint8 HxW, values index SEMANTIC_CLASSES
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from vtg_gym.collision import CollisionClass
from vtg_gym.render.frame import LOT, MARKING, OBJECT, ROAD, SIDEWALK, SKY, Frame

#: Semantic class ids 6 and 7, after the surface classes 0..5 (LOT, ROAD, SIDEWALK, MARKING, OBJECT, SKY).
VEHICLE, PEDESTRIAN = 6, 7

#: Class names by id: ``SEMANTIC_CLASSES[labels[v, u]]`` names what pixel (v, u) shows.
SEMANTIC_CLASSES: tuple[str, ...] = tuple(
    name for _, name in sorted({LOT: "lot", ROAD: "road", SIDEWALK: "sidewalk", MARKING: "marking",
                                OBJECT: "object", SKY: "sky", VEHICLE: "vehicle", PEDESTRIAN: "pedestrian"}.items()))

#: The classes a learner must not lose when it pools labels onto a coarser grid, most important first.
ROAD_USERS: tuple[int, ...] = (PEDESTRIAN, VEHICLE)

_CLASS_OF_COLLISION = {CollisionClass.VEHICLE: VEHICLE, CollisionClass.PEDESTRIAN: PEDESTRIAN}


def semantic_labels(frame: Frame, body_classes: Mapping[int, CollisionClass]) -> np.ndarray:
    """uint8 HxW class ids (``SEMANTIC_CLASSES``): the frame's surface classes, with the pixels of
    ``body_classes``' vehicles and pedestrians (a traffic's ``body_classes``) relabelled.

    Raises ValueError if the frame was rendered without body ids (``render_frame(..., bodies=True)``).
    """
    if frame.body is None:
        raise ValueError("the frame has no body ids: render it with render_frame(..., bodies=True)")
    labels = frame.surface.copy()
    for collision, klass in _CLASS_OF_COLLISION.items():
        ids = np.fromiter((b for b, c in body_classes.items() if c == collision), dtype=np.int32)
        if ids.size:
            labels[np.isin(frame.body, ids)] = klass
    return labels


#: An RGB colour per class id, to draw labels (``SEMANTIC_COLORS[labels]`` is an HxWx3 image).
SEMANTIC_COLORS = np.array([[150, 130, 60], [70, 70, 70], [200, 200, 200], [255, 255, 255], [40, 110, 230],
                            [140, 200, 235], [230, 30, 30], [30, 220, 60]], np.uint8)
