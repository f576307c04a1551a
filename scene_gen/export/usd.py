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


def texture_files(scene: Scene, texture_dir: str) -> dict[str, np.ndarray]:
    """Relative path (under `texture_dir`) -> (H, W, 3) uint8 image of every distinct texture of the scene's
    elements, `<texture_dir>/e<index>.png` named by the first element using it."""
    out: dict[str, np.ndarray] = {}
    seen: dict[int, str] = {}
    for index, element in enumerate(scene.elements):
        tex = element.asset.texture
        if tex is not None and id(tex.image) not in seen:
            seen[id(tex.image)] = f"{texture_dir}/e{index:03d}.png"
            out[seen[id(tex.image)]] = tex.image
    return out


def _texture_paths(scene: Scene, texture_dir: str) -> dict[int, str]:
    """Element index -> relative path of its texture image (see `texture_files`)."""
    by_image = {id(img): rel for rel, img in texture_files(scene, texture_dir).items()}
    return {i: by_image[id(e.asset.texture.image)] for i, e in enumerate(scene.elements) if e.asset.texture is not None}


def _bind_preview_surface(stage, mesh, path: str, element, texture_path: str | None) -> None:
    """UsdPreviewSurface of the element's first material, its texture through UsdUVTexture (st primvar)."""
    from pxr import Sdf, UsdGeom, UsdShade, Vt

    asset = element.asset
    mat = asset.materials[0]
    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, f"{path}/PreviewSurface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(mat.roughness))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(float(mat.metallic))
    surface.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(0)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    if texture_path is not None:
        primvars = UsdGeom.PrimvarsAPI(mesh.GetPrim())
        st = primvars.CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
        st.Set(Vt.Vec2fArray.FromNumpy(asset.texture.uv.astype(np.float32)))
        reader = UsdShade.Shader.Define(stage, f"{path}/stReader")
        reader.CreateIdAttr("UsdPrimvarReader_float2")
        reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
        tex = UsdShade.Shader.Define(stage, f"{path}/DiffuseTexture")
        tex.CreateIdAttr("UsdUVTexture")
        tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(f"./{texture_path}")
        tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
        tex.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
        tex.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
        tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
        surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(tex.ConnectableAPI(), "rgb")
    else:
        # displayColor carries the vertex colours; the surface reads them through a primvar reader
        reader = UsdShade.Shader.Define(stage, f"{path}/colorReader")
        reader.CreateIdAttr("UsdPrimvarReader_float3")
        reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("displayColor")
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float3)
        surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(reader.ConnectableAPI(), "result")
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)


def build_stage(scene: Scene, texture_dir: str = "textures"):
    """An in-memory Usd.Stage of `scene` (see `export_usd`); texture files are referenced as
    `./<texture_dir>/e<index>.png` (written by `export_usd`, listed by `texture_files`)."""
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
    UsdGeom.Scope.Define(stage, f"{WORLD}/Looks")
    tex_paths = _texture_paths(scene, texture_dir)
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
        _bind_preview_surface(stage, mesh, f"{WORLD}/Looks/{node_name(index, element)}", element, tex_paths.get(index))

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


def usd_bytes(scene: Scene, suffix: str = ".usda", texture_dir: str = "textures") -> bytes:
    """The bytes of the stage of `scene` in the layer format of `suffix` (.usda, .usdc or .usd = usdc)."""
    if suffix not in USD_SUFFIXES:
        raise ConfigError(f"USD output needs a suffix in {', '.join(USD_SUFFIXES)}, got {suffix!r}")
    stage = build_stage(scene, texture_dir)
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
    - Looks: each mesh is bound to `/World/Looks/<node name>`, a UsdPreviewSurface (roughness and
      metallic of the asset's first material) whose diffuseColor reads the displayColor primvar, or
      for a textured asset a UsdUVTexture (sRGB, repeat wrapping) of `<stem>_textures/e<index>.png`
      (written beside the stage) through a UsdPrimvarReader_float2 of the `st` primvar (per-vertex UVs).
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
    texture_dir = f"{path.stem}_textures"
    for rel, image in texture_files(scene, texture_dir).items():
        (path.parent / texture_dir).mkdir(exist_ok=True)
        write_bytes_atomic(path.parent / rel, _png(image))
    return write_bytes_atomic(path, usd_bytes(scene, suffix, texture_dir))


def _png(image: np.ndarray) -> bytes:
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image)).save(buf, format="PNG")
    return buf.getvalue()
