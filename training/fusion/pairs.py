"""Which image pairs to run the two-view network on (DUSt3R's ``make_pairs`` scene graphs).

Every unordered pair is returned in both orders (``(i, j)`` and ``(j, i)``), as DUSt3R does: each
image is then the *first* view of some pair, so its pointmap is predicted in its own camera frame
(which gives its focal length and pose), and each pair is seen twice for the alignment.
"""

from __future__ import annotations

GRAPHS = ("complete", "swin", "oneref")


def pair_graph(n_images: int, kind: str = "complete", window: int = 2, ref: int = 0) -> list[tuple[int, int]]:
    """Ordered image pairs over ``n_images`` images.

    - ``complete``: all pairs;
    - ``swin``: each image with the next ``window`` images, cyclically (a sliding window);
    - ``oneref``: the reference image ``ref`` with every other image.

    A single image gives ``[(0, 0)]`` (the monocular case: the image paired with itself).
    """
    if n_images < 1:
        raise ValueError("pair_graph: need at least one image")
    if kind not in GRAPHS:
        raise ValueError(f"unknown pair graph {kind!r}; choose one of {', '.join(GRAPHS)}")
    if n_images == 1:
        return [(0, 0)]
    edges: set[tuple[int, int]] = set()
    if kind == "complete":
        edges = {(i, j) for i in range(n_images) for j in range(i + 1, n_images)}
    elif kind == "swin":
        if window < 1:
            raise ValueError("pair_graph: window must be >= 1")
        for i in range(n_images):
            for k in range(1, min(window, n_images - 1) + 1):
                j = (i + k) % n_images
                edges.add((min(i, j), max(i, j)))
    else:
        if not 0 <= ref < n_images:
            raise ValueError(f"pair_graph: reference image {ref} outside 0..{n_images - 1}")
        edges = {(min(ref, j), max(ref, j)) for j in range(n_images) if j != ref}
    ordered = []
    for i, j in sorted(edges):
        ordered += [(i, j), (j, i)]
    return ordered


def is_connected(n_images: int, pairs: list[tuple[int, int]]) -> bool:
    """Whether the pairs connect all images (global alignment needs one component)."""
    parent = list(range(n_images))

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for i, j in pairs:
        parent[find(i)] = find(j)
    return len({find(i) for i in range(n_images)}) == 1
