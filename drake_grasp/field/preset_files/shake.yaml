# After ACRONYM (Eppner et al., ICRA 2021): close, lift, hold, then shake the hand along and
# about each of its axes. FleX's shaking parameters were never released
# (NVlabs/6dof-graspnet#22); the strokes and frequencies are ours (drake_grasp.sim.protocols.Shake):
# 5 cm at 3 Hz (0.91 g peak), 0.5 rad at 2 Hz, two cycles per leg.
name: shake
description: close, lift, hold, then shake along and about the hand's axes (ours, after ACRONYM)
source: "ACRONYM (Eppner et al. 2021) closes then shakes; amplitudes and frequencies are ours"
protocol: shake
# 1.5 ms, not the label's 5 ms: at 5 ms the shake's rotation legs about the hand origin moved
# the free object 2.56 mm along the chords of the hand's arc (docs/simulation.md "Physics
# settings: the study"; verdicts were the same at 1, 2 and 5 ms). The legs now turn about the
# object's centre of mass, which removes that drift; the step stays at 1.5 ms because SAP's
# friction creep under a sustained load falls with it (docs/simulation.md "Shake motion:
# where it comes from").
time_step: 0.0015
