"""The pole-free descent steps of each method (docs/position_optimization.md): the force
residual (:mod:`.force`), the moment residual (:mod:`.moment`), the null-space projection
(:mod:`.null_space`), the joint Gauss-Newton step on meshes (:mod:`.joint`), and which of them
a grasp takes in which phase (:mod:`.switching`)."""
