"""People: Anny bodies with phenotype priors, garments and hair, SMPL-family motions (AMASS
files or the built-in pose library) retargeted onto Anny, and collision-free placement in rooms.
See docs/people.md."""
