"""From pairwise predictions to one human-aware 3D scene: pair graphs (:mod:`.pairs`), global
alignment (:mod:`.alignment`), person-ID association (:mod:`.instances`), semantic fusion
(:mod:`.semantics`) and exports (:mod:`.export`)."""
