"""Leave-one-out nearest-neighbour classification and neighbour lists from a distance matrix.

Public names: nearest_neighbour_summary, classification_summary, nearest_lists.
"""

from typing import Any

import numpy as np


def nearest_neighbour_summary(matrix: np.ndarray, labels: list[str | None]) -> dict[str, Any]:
    """Leave-one-out 1-nearest-neighbour classification: accuracy, per-class accuracy, confusion matrix.

    Parameters
    ----------
    matrix : ndarray, shape (files, files)
    labels : list of str or None, (files,)
        Files without a label are neither classified nor used as neighbours. Ties go to the lower index.

    Examples
    --------
    >>> summary = nearest_neighbour_summary(np.array([[0, 1, 5], [1, 0, 4], [5, 4, 0]]), ["a", "a", "b"])
    >>> summary["accuracy"], summary["confusion"]
    (0.6666666666666666, [[2, 0], [1, 0]])
    """
    matrix = np.asarray(matrix, float)
    usable = np.array([label is not None for label in labels])
    index = np.flatnonzero(usable)
    names = [str(labels[k]) for k in index]
    block = matrix[np.ix_(index, index)].copy()
    np.fill_diagonal(block, np.inf)
    predicted = [names[k] for k in np.argmin(block, axis=1)]
    return classification_summary(names, predicted)


def classification_summary(names: list[str], predicted: list[str]) -> dict[str, Any]:
    """Accuracy, per-class accuracy and confusion matrix (rows true, columns predicted) of ``predicted`` labels
    against the true ``names`` (one per classified motion).

    >>> classification_summary(["a", "a", "b"], ["a", "b", "b"])["accuracy"]
    0.6666666666666666
    """
    classes = sorted(set(names))
    confusion = np.zeros((len(classes), len(classes)), int)
    for truth, guess in zip(names, predicted):
        confusion[classes.index(truth), classes.index(guess)] += 1
    per_class = {c: float(confusion[k, k] / confusion[k].sum()) for k, c in enumerate(classes)}
    return {
        "accuracy": float(np.mean([t == p for t, p in zip(names, predicted)])),
        "per_class": per_class,
        "classes": classes,
        "confusion": confusion.tolist(),
        "confusion_rows": "true class",
        "confusion_columns": "predicted class",
    }


def nearest_lists(files: list[str], matrix: np.ndarray, k: int) -> list[dict[str, Any]]:
    """For each file its ``k`` nearest other files by ``matrix`` (files, files), nearest first (ties: lower index)."""
    result = []
    for i, row in enumerate(np.asarray(matrix, float)):
        order = [j for j in np.argsort(row, kind="stable") if j != i][:k]
        result.append({"file": files[i], "neighbours": [{"file": files[j], "distance": float(row[j])} for j in order]})
    return result
