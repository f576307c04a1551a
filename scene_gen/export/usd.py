"""Scene -> OpenUSD stage (.usda text or .usdc binary) with semantics and UsdPhysics schemas."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from scene_gen.export._common import check_output_file, is_object, node_name, rigid_properties
from toolkit.contracts import Scene
from toolkit.errors import ConfigError
from toolkit.io import write_bytes_atomic
from toolkit.taxonomy import class_name

USD_SUFFIXES = (".usda", ".usdc", ".usd")
WORLD = "/World"
#: Isaac Sim's (pre-4.5) semantics schema: applied API instance and its two string attributes.
ISAAC_SEMANTICS_SCHEMA = "SemanticsAPI:Semantics"
ISAAC_SEMANTIC_TYPE = "semantic:Semantics:params:semanticType"
ISAAC_SEMANTIC_DATA = "semantic:Semantics:params:semanticData"
GRAVITY = 9.81


def _principal_axes(inertia: np.ndarray):
    """(diagonal inertia (3,), Gf.Quatf of the principal axes in the object frame)."""
    from pxr import Gf

    values, vectors = np.linalg.eigh(inertia)
    if np.linalg.det(vectors) < 0:
        vectors[:, 2] *= -1
    # Gf matrices act on row vectors: the USD matrix of rotation R is R transposed.
    rot = Gf.Matrix3d(*vectors.T.reshape(-1).tolist()).ExtractRotation().GetQuat()
    q = Gf.Quatf(float(rot.GetReal()), *(float(x) for x in rot.GetImaginary()))
    return values, q


def build_stage(scene: Scene):
    """An in-memory Usd.Stage of `scene` (see `export_usd`)."""
    from pxr import Gf, Sdf, Tf, Usd, UsdGeom, UsdPhysics, UsdShade, Vt

    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdPhysics.SetStageKilogramsPerUnit(stage, 1.0)
    world = UsdGeom.Xform.Define(stage, WORLD)
    stage.SetDefaultPrim(world.GetPrim())
    stage.GetRootLayer().customLayerData = {"tabletop:scene_id": scene.scene_id, "tabletop:seed": int(scene.seed)}

    physics_scene = UsdPhysics.Scene.Define(stage, f"{WORLD}/PhysicsScene")
    physics_scene.CreateGravityDirectionAttr(Gf.Vec3f(0.0, 0.0, -1.0))
    physics_scene.CreateGravityMagnitudeAttr(GRAVITY)

    materials: dict[str, UsdShade.Material] = {}
    UsdGeom.Scope.Define(stage, f"{WORLD}/PhysicsMaterials")
    for index, element in enumerate(scene.elements):
        cname = class_name(element.class_id)
        mesh = UsdGeom.Mesh.Define(stage, f"{WORLD}/{node_name(index, element)}")
        prim = mesh.GetPrim()
        asset = element.asset
        mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(asset.vertices.astype(np.float32)))
        mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(asset.faces), 3, np.int32)))
        mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(asset.faces.reshape(-1).astype(np.int32)))
        mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
        lo, hi = asset.vertices.min(axis=0), asset.vertices.max(axis=0)
        mesh.CreateExtentAttr(Vt.Vec3fArray([Gf.Vec3f(*lo.tolist()), Gf.Vec3f(*hi.tolist())]))
        colors = (asset.vertex_colors.astype(np.float32) / np.float32(255.0)).astype(np.float32)
        mesh.CreateDisplayColorPrimvar(UsdGeom.Tokens.vertex).Set(Vt.Vec3fArray.FromNumpy(colors))
        mesh.AddTransformOp().Set(Gf.Matrix4d(*element.T_world_from_object.T.reshape(-1).tolist()))

        # Semantics: Isaac Sim's SemanticsAPI (old schema), UsdSemantics labels (new), plain attributes.
        prim.AddAppliedSchema(ISAAC_SEMANTICS_SCHEMA)
        prim.CreateAttribute(ISAAC_SEMANTIC_TYPE, Sdf.ValueTypeNames.String).Set("class")
        prim.CreateAttribute(ISAAC_SEMANTIC_DATA, Sdf.ValueTypeNames.String).Set(cname)
        try:
            from pxr import UsdSemantics

            UsdSemantics.LabelsAPI.Apply(prim, "class").CreateLabelsAttr(Vt.TokenArray([cname]))
        except ImportError:  # USD older than 25.02
            pass
        prim.CreateAttribute("tabletop:class_id", Sdf.ValueTypeNames.Int, custom=True).Set(element.class_id)
        prim.CreateAttribute("tabletop:instance_id", Sdf.ValueTypeNames.Int, custom=True).Set(element.instance_id)
        prim.CreateAttribute("tabletop:class_name", Sdf.ValueTypeNames.String, custom=True).Set(cname)
        prim.CreateAttribute("tabletop:element_index", Sdf.ValueTypeNames.Int, custom=True).Set(index)

        # Physics: every element collides (convex decomposition); objects are rigid bodies with mass.
        props = rigid_properties(element)
        UsdPhysics.CollisionAPI.Apply(prim)
        UsdPhysics.MeshCollisionAPI.Apply(prim).CreateApproximationAttr(UsdPhysics.Tokens.convexDecomposition)
        if is_object(element):
            UsdPhysics.RigidBodyAPI.Apply(prim)
            mass = UsdPhysics.MassAPI.Apply(prim)
            mass.CreateMassAttr(props.mass)
            mass.CreateCenterOfMassAttr(Gf.Vec3f(*props.com.tolist()))
            diagonal, axes = _principal_axes(props.inertia)
            mass.CreateDiagonalInertiaAttr(Gf.Vec3f(*diagonal.tolist()))
            mass.CreatePrincipalAxesAttr(axes)
        if cname not in materials:
            material = UsdShade.Material.Define(stage, f"{WORLD}/PhysicsMaterials/{Tf.MakeValidIdentifier(cname)}")
            api = UsdPhysics.MaterialAPI.Apply(material.GetPrim())
            api.CreateStaticFrictionAttr(props.friction)
            api.CreateDynamicFrictionAttr(props.friction)
            api.CreateRestitutionAttr(0.0)
            materials[cname] = material
        binding = UsdShade.MaterialBindingAPI.Apply(prim)
        binding.Bind(materials[cname], UsdShade.Tokens.weakerThanDescendants, "physics")
    return stage


def usd_bytes(scene: Scene, suffix: str = ".usda") -> bytes:
    """The bytes of the stage of `scene` in the layer format of `suffix` (.usda, .usdc or .usd = usdc)."""
    if suffix not in USD_SUFFIXES:
        raise ConfigError(f"USD output needs a suffix in {', '.join(USD_SUFFIXES)}, got {suffix!r}")
    stage = build_stage(scene)
    layer = stage.GetRootLayer()  # the stage must stay alive while its anonymous layer is used
    if suffix == ".usda":
        return layer.ExportToString().encode("utf-8")
    with tempfile.TemporaryDirectory(prefix="tabletop-usd-") as tmp:
        target = Path(tmp) / f"scene{suffix}"
        if not layer.Export(str(target)):
            raise OSError(f"USD could not write {target}")
        data = target.read_bytes()
    del layer, stage
    return data


def export_usd(scene: Scene, path: str | os.PathLike[str]) -> Path:
    """Write `scene` as a USD stage; `.usda` gives text, `.usdc` (or `.usd`) the binary crate format.

    - Stage: upAxis Z, metersPerUnit 1, kilogramsPerUnit 1, default prim `/World` (an Xform).
    - One `UsdGeom.Mesh` per element at `/World/e<index>_inst<instance>_cls<class id>` (the GLB node
      names): points in the object frame (float32), a single `xformOp:transform` = T_world_from_object,
      triangle faces, `primvars:displayColor` per vertex, subdivisionScheme none.
    - Semantics on each mesh: Isaac Sim's applied `SemanticsAPI:Semantics` with
      `semantic:Semantics:params:semanticType = "class"` and `...:semanticData = <class name>`;
      `UsdSemantics.LabelsAPI` instance "class" (`semantics:labels:class = [<class name>]`, read by
      Isaac Sim 4.5+); custom `tabletop:class_id`, `tabletop:instance_id`, `tabletop:class_name`,
      `tabletop:element_index`.
    - Physics: `/World/PhysicsScene` (gravity 9.81 along -z); CollisionAPI + MeshCollisionAPI
      (approximation convexDecomposition) on every mesh; RigidBodyAPI + MassAPI (mass, centre of
      mass, principal inertia from `physical_properties` with the class density) on objects only, so
      the table and floor are static colliders; one physics material per class (static = dynamic
      friction from `class_physics`, restitution 0) bound with purpose "physics".
    """
    path = check_output_file(path)
    suffix = path.suffix.lower()
    if suffix not in USD_SUFFIXES:
        raise ConfigError(f"{path}: USD output needs a suffix in {', '.join(USD_SUFFIXES)}")
    return write_bytes_atomic(path, usd_bytes(scene, suffix))
