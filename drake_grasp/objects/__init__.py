"""Objects: THE one place an object's shape, mass, friction, model and rest pose come from.

:func:`~drake_grasp.objects.load.load_object` (every source goes through it) returns a
:class:`~drake_grasp.objects.description.GraspObject`; everything downstream takes its facts
from it: the position controllers its ``shape``, the force optimiser its ``friction``,
``torsional_friction`` and weight (``GraspObject.weight_wrench``), the simulation its
``model_url`` (with the mass and the contact friction of object AND fingers set to the
description's values, see :mod:`drake_grasp.sim.scene`), the reports its name and numbers.

Mass and friction are read from the model file once (SDF ``<mass>``, ``drake:mu_dynamic`` /
``drake:mu_static``); the keyword overrides of ``load_object`` replace them everywhere.
The torsional friction gamma (soft-finger model, thesis 2.4, a length [m]) is not a property
of Drake's contact model; it is the registered object's value (the thesis' 0.2 m for both
shipped objects) unless overridden.

Sources:

* the registered names ``"cube"`` (the thesis cube, edge 0.05 m, 2.0 kg, mu 0.33) and
  ``"hexagonal_prism"`` (Fig. 6.1, 1.0 kg, mu 0.33);
* an SDF or URDF file or a ``package://`` URL of one (e.g. Drake's YCB objects,
  ``package://drake_models/ycb/006_mustard_bottle.sdf``): mass, centre of mass and friction
  from the file (mu ``DEFAULT_FRICTION`` of :mod:`~drake_grasp.objects.description` when it
  declares none, ``friction_source`` says so), the shape from its visual mesh (the real
  surface; the collision proxy otherwise), the simulation loads the file itself (its own
  collision geometry);
* a mesh file (OBJ, STL, PLY, glTF/GLB): needs ``mass`` (or ``density``); O is the mesh frame
  shifted to its centre of mass; inertia from the mesh when it is watertight, else from its
  convex hull (``mass_properties_from``); the simulation gets a generated SDF whose visual is
  the mesh and whose collision geometry is its convex hull or, for a non-convex mesh, a convex
  decomposition (CoACD; ``collision_from``, :mod:`drake_grasp.geometry.decomposition`), point
  contact.

Rest pose of a file's object (the registered ones carry their own): on a face of its bounding
box, the lowest that stands at least 4 cm tall among those whose thinner horizontal side fits
the opening of the hand given to ``load_object`` (``hand=``; the parallel jaw opens 8 cm), that
side along the closing axis of the default grasp (:mod:`drake_grasp.objects.rest_pose`).

Modules: :mod:`~drake_grasp.objects.description` (:class:`GraspObject`),
:mod:`~drake_grasp.objects.registry` (the shipped objects), :mod:`~drake_grasp.objects.load`
(``load_object``), :mod:`~drake_grasp.objects.from_model` (SDF/URDF),
:mod:`~drake_grasp.objects.from_mesh` (bare meshes), :mod:`~drake_grasp.objects.rest_pose`.
"""

from drake_grasp._lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(
    __name__, {"description": ["GraspObject"], "load": ["load_object"]}
)
