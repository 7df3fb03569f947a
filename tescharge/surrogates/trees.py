"""Array evaluation of a fitted XGBoost regression ensemble, for few rows at a time.

A recursive day forecast calls its model once per step on one or a few rows,
where XGBoost's per-call overhead (a fraction of a millisecond) dominates. This module reads
the booster's own JSON model and walks all trees at once with numpy: every tree's
node index advances one level per iteration, so a call costs a few array
operations per level whatever the number of trees.

The walk follows XGBoost's rules exactly: features and thresholds in float32, go
left when ``x < threshold``, a missing (NaN) feature follows the node's default
direction, the prediction is the base score plus the leaf values added in tree
order in float32. Only numerical splits of a single-target ``gbtree`` are supported;
anything else is refused.
"""
from __future__ import annotations

import json

import numpy as np

from ..errors import InputError


class TreeEnsemble:
    """Padded node arrays of all trees of a booster (one row per tree)."""

    def __init__(self, booster):
        model = json.loads(bytes(booster.save_raw(raw_format="json")))["learner"]
        gb = model["gradient_booster"]
        if gb.get("name") != "gbtree":
            raise InputError(f"only gbtree boosters are supported, not {gb.get('name')!r}")
        param = model["learner_model_param"]
        if int(param.get("num_target", "1")) != 1 or int(param.get("num_class", "0")) > 1:
            raise InputError("only single-target regression boosters are supported")
        trees = gb["model"]["trees"]
        if any(any(t["split_type"]) for t in trees):
            raise InputError("categorical splits are not supported")
        base = param["base_score"].strip("[]")
        self.base_score = np.float32(float(base))
        n_nodes = max(len(t["left_children"]) for t in trees)
        shape = (len(trees), n_nodes)
        self.left = np.full(shape, -1, np.int64)
        self.right = np.full(shape, -1, np.int64)
        self.feature = np.zeros(shape, np.int64)
        self.threshold = np.zeros(shape, np.float32)
        self.default_left = np.zeros(shape, bool)
        for i, t in enumerate(trees):
            k = len(t["left_children"])
            self.left[i, :k] = t["left_children"]
            self.right[i, :k] = t["right_children"]
            self.feature[i, :k] = t["split_indices"]
            self.threshold[i, :k] = t["split_conditions"]  # leaf value on leaves
            self.default_left[i, :k] = np.asarray(t["default_left"], bool)
        self.leaf = self.left < 0
        self.depth = self._depth_by_walk()
        # Flat copies for the walk; a leaf points to itself, so walking past it stays put.
        self._n_trees = len(trees)
        self._base = np.arange(len(trees)) * n_nodes
        own = np.broadcast_to(np.arange(n_nodes), shape)
        self._left = np.where(self.leaf, own, self.left).ravel()
        self._right = np.where(self.leaf, own, self.right).ravel()
        self._feature = np.where(self.leaf, 0, self.feature).ravel()
        self._threshold = self.threshold.ravel()
        self._default_left = self.default_left.ravel()

    def _depth_by_walk(self) -> int:
        """Depth of the deepest leaf over all trees."""
        best = 0
        for i in range(len(self.left)):
            depth = {0: 0}
            stack = [0]
            while stack:
                nd = stack.pop()
                if self.left[i, nd] >= 0:
                    for ch in (self.left[i, nd], self.right[i, nd]):
                        depth[int(ch)] = depth[nd] + 1
                        stack.append(int(ch))
                else:
                    best = max(best, depth[nd])
        return best

    def predict(self, x) -> np.ndarray:
        """Predictions for rows ``x`` (n, n_features), float32 like XGBoost, returned as float64.

        Sums in XGBoost's order, so the result equals ``booster.inplace_predict`` bit for bit
        (tested on the package's boosters).
        """
        x = np.atleast_2d(np.asarray(x, np.float32))
        n = x.shape[0]
        nf = x.shape[1]
        base = self._base[None, :]
        node = np.zeros((n, self._n_trees), np.int64)
        xflat = x.ravel()
        xrow = (np.arange(n) * nf)[:, None]
        nan = np.isnan(xflat).any()
        for _ in range(self.depth):
            idx = base + node
            v = xflat.take(xrow + self._feature.take(idx))
            go_left = v < self._threshold.take(idx)
            if nan:
                go_left = np.where(np.isnan(v), self._default_left.take(idx), go_left)
            node = np.where(go_left, self._left.take(idx), self._right.take(idx))
        leaves = self._threshold.take(base + node)
        # XGBoost starts from the base score and adds the trees' leaves one by one in float32;
        # a cumulative sum keeps that order (a plain sum pairs terms differently).
        terms = np.concatenate([np.full((n, 1), self.base_score, np.float32), leaves], axis=1)
        return np.cumsum(terms, axis=1, dtype=np.float32)[:, -1].astype(np.float64)
