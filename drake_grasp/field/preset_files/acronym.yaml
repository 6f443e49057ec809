# ACRONYM / FleX (Eppner et al., ICRA 2021): the hand closes on the floating object, then
# shakes; a grasp succeeds when the object is still in the gripper. FleX's code and shaking
# parameters were never released (NVlabs/6dof-graspnet#22), so this preset is `shake` with
# four free parameters a fit to FleX's labels may change (docs/labelling.md, "The `acronym`
# preset reproduces FleX's ACRONYM labels (a fit)"):
#   friction                  effective Coulomb friction (null: the file's object/friction, 1.0)
#   gravity                   |g| [m/s^2] of the lift and shake (null: 9.81; 0: weightless, as a
#                             FleX grasp scene of ACRONYM's group runs)
#   object_during_closing     free (FleX's floating object) or held
#   shake.translation_stroke  the shake's amplitude [m] (its frequency stays 3 Hz)
# NOT FITTED: these are `shake`'s numbers. Three fits were run and none transferred
# (benchmarks/RESULTS.md, "acronym preset against FleX"; docs/labelling.md "The `acronym`
# preset reproduces FleX's ACRONYM labels (a fit)"):
# * 2026-12-25, 44 grasps (seeds 0-2): friction 2.0 by kappa; unseen seeds 10-12 0.773 /
#   kappa 0.052 against mu = 1's 0.818 / 0.102, balanced seed 20 0.53 / 0.06 against 0.59 / 0.18.
# * 2026-12-25 (later), 100 grasps half FleX successes, half failures (balanced seed 30),
#   friction 0.1-1.0: 0.2 by kappa (0.84 / 0.68, the same over grasp folds, 0.80 / 0.60 over
#   the table's parts). Unseen balanced seed 31: 0.81 / 0.62 against mu = 1's 0.59 / 0.18;
#   but unseen natural seeds 8 and 9 (78 % FleX successes, as the field labels), pooled:
#   0.603 / 0.281 against mu = 1's 0.725 / 0.291 (at mu = 0.2 the closing squirts out many of
#   FleX's narrow pinches).
# * 2026-12-25 (third), balanced seed 30, friction 0.2-1.0 x gravity 9.81 / 0, chosen by kappa
#   at the table's FleX success rate (0.7795): friction 0.3, gravity 0 (0.809 / 0.535 at that
#   rate). Unseen natural seeds 40-41 (183 grasps): 0.683 / 0.291 against mu = 1's 0.814 /
#   0.307 (the closing at mu = 0.3 turns FleX's successes out of the pads).
# A fit that does worse than the faithful physics on grasps it was not fitted to is not
# shipped; a fitted copy must set `fitted: true` and say in `fit` what it was fitted to.
name: acronym
description: close on the floating object, lift, shake (ACRONYM/FleX); not fitted (no fit transferred)
source: "ACRONYM (Eppner et al. 2021; NVlabs/acronym): close then shake; the shake is ours (`shake`)"
fitted: false
fit: ""
protocol: shake
# 1.5 ms, not the label's 5 ms: at 5 ms the shake's rotation legs about the hand origin moved
# the free object 2.56 mm along the chords of the hand's arc (docs/simulation.md "Physics
# settings: the study"; verdicts were the same at 1, 2 and 5 ms). The legs now turn about the
# object's centre of mass, which removes that drift; the step stays at 1.5 ms because SAP's
# friction creep under a sustained load falls with it (docs/simulation.md "Shake motion:
# where it comes from").
time_step: 0.0015
friction: null
gravity: null
object_during_closing: free
shake:
  translation_stroke: 0.05
