# ACRONYM / FleX (Eppner et al., ICRA 2021): the hand closes on the floating object, then
# shakes; a grasp succeeds when the object is still in the gripper. FleX's code and shaking
# parameters were never released (NVlabs/6dof-graspnet#22), so this preset is `shake` with
# its free parameters fitted to FleX's labels (docs/labelling.md, "The `acronym` preset
# reproduces FleX's ACRONYM labels"):
#   friction                  effective Coulomb friction (the file's object/friction is 1.0)
#   object_during_closing     free (FleX's floating object) or held
#   shake.translation_stroke  the shake's amplitude [m] (its frequency stays 3 Hz)
# A FIT, not physics: mu = 2 is what makes our closing keep FleX's successes, not a measured
# friction, and on grasps it was not fitted to it did no better than mu = 1 (the fit's text).
# Refit with benchmarks/studies/acronym_fit.py when the physics changes.
name: acronym
description: close on the floating object, lift, shake (ACRONYM/FleX), friction fitted to FleX's labels
source: "ACRONYM (Eppner et al. 2021; NVlabs/acronym): close then shake; the shake is ours (`shake`); friction fitted to FleX's object_in_gripper"
fitted: true
fit: >-
  Fitted by benchmarks/studies/acronym_fit.py on 2026-12-25 (physics of commit 0ac171e: the
  5 x 5 point pads, the shake's rotations about the object's centre of mass) to FleX's
  grasps/qualities/flex/object_in_gripper of ACRONYM's calibration table
  Table_99cf659ae2fe4b87b72437fd995483b_0.009700376721042367.h5 (Panda, mu 1.0, 0.1015 kg):
  44 grasps, the union of seeded samples of 15 (seeds 0, 1, 2; FleX held 41 of them). Grid
  friction 1.0, 2.0 (on the previous physics also 1.5, and shake.translation_stroke 0.05,
  0.1: the stroke changed at most 2 verdicts; the object held while closing and squeezes of
  35 and 20 N were worse), chosen by Cohen's kappa. Chosen: friction = 2.0,
  object_during_closing = free, shake.translation_stroke = 0.05. In sample: accuracy 0.864,
  kappa 0.337 (the file's mu = 1.0: 0.705, 0.139); 3 grasp folds, each choosing these values,
  pooled held out: 0.864, 0.337; table parts, each choosing these values: legs 0.885 / 0.339,
  top 0.833 / 0.341. On 44 unseen grasps (seeds 10, 11, 12 without the fit's) it does not
  transfer: 0.773 / 0.052 against the file's mu = 1.0 0.818 / 0.102. Issue 25's acceptance
  (0.85 on the table, 0.80 with kappa 0.5 held out) is not reached (benchmarks/RESULTS.md,
  "acronym preset against FleX"; docs/labelling.md).
protocol: shake
# 1.5 ms, not the label's 5 ms: each step moves the free object along a chord of the hand's arc
# in the rotation legs, r (omega h)^2 / 2 outward, 2.56 mm over the shake at 5 ms, 1.03 mm at
# 2 ms and about 0.77 mm here (docs/simulation.md "Physics settings: the study"; benchmarks/
# RESULTS.md "physics_settings"); verdicts are the same at 1, 2 and 5 ms.
time_step: 0.0015
friction: 2.0
object_during_closing: free
shake:
  translation_stroke: 0.05
