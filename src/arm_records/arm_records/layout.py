"""std_msgs/MultiArrayLayout of the suite's arrays: labelled dimensions, row-major.

A dimension's label is a name, or ``"kind:name1,name2,..."`` when its entries are named
(``"marker:M1,M2"``, ``"channel:biceps,triceps"``, ``"control:u1,u2"``); dim[i].stride is
the product of the sizes of dimensions i.. (the ROS convention), data_offset 0.
"""
from __future__ import annotations

import numpy as np


def named(kind, names):
    """``"kind:a,b,..."``; a comma inside a name becomes '_' (the separator)."""
    return kind + ":" + ",".join(str(x).replace(",", "_") for x in names)


def names_of(label):
    """The names of a ``"kind:a,b"`` label ([] for a plain label)."""
    label = label or ""
    return label.split(":", 1)[1].split(",") if ":" in label else []


def dimensions(shape, labels):
    """[(label, size, stride)] of an array of ``shape`` with one label per dimension."""
    shape = [int(s) for s in shape]
    if len(labels) != len(shape):
        raise ValueError(f"{len(labels)} labels for {len(shape)} dimensions")
    strides = [int(np.prod(shape[i:])) for i in range(len(shape))]
    return [(str(lab), s, st) for lab, s, st in zip(labels, shape, strides)]


def layout_msg(types, shape, labels):
    """The MultiArrayLayout of an array of ``shape`` built from ``types``: a rosbags type
    store's ``types`` or any mapping of type names to message classes."""
    Dim = types["std_msgs/msg/MultiArrayDimension"]
    return types["std_msgs/msg/MultiArrayLayout"](
        dim=[Dim(label=lab, size=s, stride=st)
             for lab, s, st in dimensions(shape, labels)], data_offset=0)


def multiarray(types, data, labels):
    """A Float64MultiArray of ``data`` (any shape, row-major), types as :func:`layout_msg`."""
    data = np.asarray(data, dtype=np.float64)
    return types["std_msgs/msg/Float64MultiArray"](
        layout=layout_msg(types, data.shape, labels), data=data.ravel())
