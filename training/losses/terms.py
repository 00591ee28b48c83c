"""The loss terms of the HAMSt3R objective, named once: the loader marks which of them each sample
supervises, the criterion weights them, the logs name them."""

# pts3d: ConfLoss on pointmaps; match: InfoNCE on descriptors; seg: Mask2Former-style instances;
# densepose: template coordinates; body: the body-mask head.
TERMS = ("pts3d", "match", "seg", "densepose", "body")

# The terms any two-view 3D dataset (no people annotations) can supervise.
GENERIC_TERMS = ("pts3d", "match")
