"""The photo rig: an image plane showing the synthesized image, one empty per feature point on its surface,
and a camera framing it. Image coordinates (x right, y down, pixel centres at integers, as the native module
takes them) map to the plane's local XY (y up); the plane is rig_maths.PLANE_HEIGHT tall (the coordinate
maths is Blender-free, in rig_maths)."""
import math
import pathlib

import bpy
import numpy as np
from mathutils import Matrix, Vector

from . import native, rig_data
from .rig_maths import grid_rest_positions, image_to_local, local_to_image, plane_size, region_pixels

SAMPLE_FACES = pathlib.Path(__file__).parent / "sample_faces"  # bundled by scripts/package-addon
MESH_CELL = 8          # pixels per quad of the plane (the mesh post-warp bends it)
MESH_MAX_CELLS = 256
EMPTY_SIZE = 0.012     # of the plane's height: a dot over an eye corner, easy to pick


class PhotoRig(rig_data.Rig):
    """The scene's photo rig, read from and written to its settings (scene.facesynth)."""
    kind = "PHOTO"
    shows_regions = True

    def performance_problem(self):
        # Only reached with the module loaded: the panel and the operators ask native's status first.
        return None if self.settings.point_count == native.core.DLIB_POINT_COUNT else super().performance_problem()

    def own_problem(self, scene):
        """Why the rig's own objects cannot show a frame, or None."""
        if self.settings.plane is None or scene.objects.get(self.settings.plane.name) != self.settings.plane:
            return "The image plane was deleted: undo, or press Set up again"
        return None

    def read_points(self, depsgraph=None):
        """The empties' positions as (N, 2) image coordinates."""
        s = self.settings
        return local_to_image(rig_data.empty_positions(s, s.plane, depsgraph)[:, :2], s.width, s.height)

    def set_points(self, points, keyframe_frame=None):
        """Moves the empties to (N, 2) image coordinates (in the plane's space); keyframes them when asked."""
        s = self.settings
        local = image_to_local(np.asarray(points, dtype=np.float64), s.width, s.height)
        rig_data.place_empties(s, np.column_stack([local, np.zeros(len(local))]), keyframe_frame)

    def rest_positions(self):
        """The plane's vertices before any mesh post-warp, as (V, 2) image coordinates (the neutral's frame)."""
        s = self.settings
        return grid_rest_positions(s.grid_columns, s.grid_rows, s.width, s.height)

    def bent_positions(self):
        """The rest grid when frames bend the plane to the points (the Plane post-warp), else None."""
        return self.rest_positions() if self.settings.warp == "PLANE" else None

    def deform(self, positions):
        """Moves the plane's vertices to (V, 2) image coordinates (rest_positions' order), on the plane (z = 0)."""
        s = self.settings
        mesh = s.plane.data
        local = image_to_local(positions, s.width, s.height)
        co = np.zeros((len(local), 3), np.float32)
        co[:, :2] = local
        if len(mesh.vertices) != len(co):
            raise RuntimeError(f"the plane's mesh '{mesh.name}' has {len(mesh.vertices)} vertices, the rig "
                               f"{len(co)}: it was edited; press Set up again")
        mesh.vertices.foreach_set("co", co.ravel())
        mesh.update()

    def flatten(self):
        self.deform(self.rest_positions())

    def refresh(self):
        """After the image's pixels changed: nothing more for a plane (its material reads the image)."""

    def image_user(self):
        """Where the rig shows its image: (owner with an `image`, its ImageUser), the plane's image node."""
        node = self.settings.plane.active_material.node_tree.nodes["FaceSynth Image"]
        return node, node.image_user


def _grid_mesh(name, columns, rows, plane_w, plane_h):
    """A flat grid of columns by rows quads, plane_w by plane_h, centred, its UVs spanning [0, 1]²: fine
    enough for the mesh post-warp to bend it as the warp bends the image."""
    u, v = np.meshgrid(np.linspace(0, 1, columns + 1), np.linspace(0, 1, rows + 1))
    co = np.zeros((u.size, 3), np.float32)
    co[:, 0], co[:, 1] = ((u - 0.5) * plane_w).ravel(), ((v - 0.5) * plane_h).ravel()
    i, j = np.meshgrid(np.arange(columns), np.arange(rows))
    corner = (j * (columns + 1) + i).ravel()
    loops = np.stack([corner, corner + 1, corner + columns + 2, corner + columns + 1], axis=1).ravel()
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(co))
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.loops.add(len(loops))
    mesh.loops.foreach_set("vertex_index", loops.astype(np.int32))
    mesh.polygons.add(len(corner))
    mesh.polygons.foreach_set("loop_start", (4 * np.arange(len(corner))).astype(np.int32))
    if bpy.app.version < (4, 0, 0):  # 4.0+ derives each face's size from the next face's loop_start (read-only)
        mesh.polygons.foreach_set("loop_total", np.full(len(corner), 4, np.int32))
    uv = mesh.uv_layers.new(name="UVMap")
    uv.data.foreach_set("uv", np.stack([u.ravel()[loops], v.ravel()[loops]], axis=1).astype(np.float32).ravel())
    mesh.update(calc_edges=True)
    mesh.validate()
    return mesh


def _material(name, image):
    """Image texture -> Emission: the plane shows the pixels as they are, unlit, in every engine."""
    material = bpy.data.materials.new(name)
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    texture = nodes.new("ShaderNodeTexImage")
    texture.name = "FaceSynth Image"
    texture.image = image
    texture.interpolation = "Linear"
    texture.extension = "EXTEND"
    texture.location = (-600, 0)
    regions = nodes.new("ShaderNodeTexImage")
    regions.name = "FaceSynth Regions"
    regions.interpolation = "Closest"
    regions.extension = "EXTEND"
    regions.location = (-600, -300)
    overlay = nodes.new("ShaderNodeMath")
    overlay.name = "FaceSynth Overlay"
    overlay.operation = "MULTIPLY"
    overlay.inputs[1].default_value = 0.0
    overlay.location = (-350, -250)
    mix = nodes.new("ShaderNodeMixRGB")
    mix.location = (-150, 0)
    emission = nodes.new("ShaderNodeEmission")
    emission.location = (50, 0)
    output = nodes.new("ShaderNodeOutputMaterial")
    output.location = (250, 0)
    links.new(texture.outputs["Color"], mix.inputs[1])
    links.new(regions.outputs["Color"], mix.inputs[2])
    links.new(regions.outputs["Alpha"], overlay.inputs[0])
    links.new(overlay.outputs[0], mix.inputs["Fac"])
    links.new(mix.outputs[0], emission.inputs["Color"])
    links.new(emission.outputs[0], output.inputs["Surface"])
    nodes.active = texture  # Solid mode's Texture colour shows the active image node
    return material


def set_regions_overlay(settings, visible):
    material = settings.plane.active_material if settings.plane is not None else None
    node = material.node_tree.nodes.get("FaceSynth Overlay") if material and material.node_tree else None
    if node is not None:
        node.inputs[1].default_value = 1.0 if visible else 0.0


SOLID_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT", "VOLUME", "POINTCLOUD", "CURVES", "GPENCIL"}


def clear_location(scene, centre, plane_w, plane_h):
    """Where a plane_w by plane_h plane standing upright and facing the front view (-Y) goes so that nothing
    stands in front of it: `centre` (the 3D cursor), moved towards the viewer (-Y) past every visible object
    whose box overlaps the plane's outline seen from the front (the start-up scene's cube sits at the cursor)."""
    margin = 0.05 * plane_h
    front = centre.y
    for obj in scene.objects:
        if obj.type not in SOLID_TYPES or not obj.visible_get():
            continue
        corners = [obj.matrix_world @ Vector(corner) for corner in obj.bound_box]
        xs, ys, zs = ([c[i] for c in corners] for i in range(3))
        overlaps = (min(xs) < centre.x + plane_w / 2 and max(xs) > centre.x - plane_w / 2 and
                    min(zs) < centre.z + plane_h / 2 and max(zs) > centre.z - plane_h / 2)
        if overlaps and min(ys) < front + margin:
            front = min(ys) - margin
    return Vector((centre.x, front, centre.z))


def build(context, model, stored_model_path, directory):
    """Creates the rig for `model` in the context's scene (which has none: rig.build_photo removes one first),
    at the 3D cursor (or in front of whatever stands there), standing upright facing the front view (-Y), and
    points the scene's settings at it."""
    scene = context.scene
    settings = scene.facesynth
    height, width, _ = model.shape
    plane_w, plane_h = plane_size(width, height)

    collection, points_collection = rig_data.new_collections(scene)

    image = bpy.data.images.new("FaceSynth Image", width, height, alpha=True, float_buffer=True)
    regions_image = bpy.data.images.new("FaceSynth Regions", width, height, alpha=True, float_buffer=True)
    regions_image.pixels.foreach_set(region_pixels(model.regions()).ravel())
    regions_image.pack()  # a picture of the model, kept in the .blend

    settings.grid_columns = max(1, min(MESH_MAX_CELLS, math.ceil(width / MESH_CELL)))
    settings.grid_rows = max(1, min(MESH_MAX_CELLS, math.ceil(height / MESH_CELL)))
    mesh = _grid_mesh("FaceSynth Plane", settings.grid_columns, settings.grid_rows, plane_w, plane_h)
    material = _material("FaceSynth", image)
    material.node_tree.nodes["FaceSynth Regions"].image = regions_image
    mesh.materials.append(material)
    plane = bpy.data.objects.new("FaceSynth Plane", mesh)
    location = clear_location(scene, scene.cursor.location, plane_w, plane_h)
    plane.matrix_world = Matrix.Translation(location) @ Matrix.Rotation(math.pi / 2, 4, "X")
    collection.objects.link(plane)

    names = model.point_names
    empty_size = EMPTY_SIZE * plane_h
    empties = []
    for index, name in enumerate(names):
        empty = rig_data.new_empty(f"FP.{index:02d}.{name}", index, plane, empty_size, points_collection)
        empty.lock_location = (False, False, True)  # stays on the plane's surface
        empties.append(empty)

    camera_data = bpy.data.cameras.new("FaceSynth Camera")
    camera_data.type = "ORTHO"
    camera_data.ortho_scale = max(plane_w, plane_h)
    camera_data.sensor_fit = "AUTO"
    camera = bpy.data.objects.new("FaceSynth Camera", camera_data)
    camera.parent = plane
    camera.location = (0.0, 0.0, 4.0 * plane_h)  # looks down the plane's -Z, at its front face
    # It sees one plane height either side of the plane: whatever is added later in front of the face, or
    # stands behind it, stays out of its renders.
    camera_data.clip_start, camera_data.clip_end = 3.0 * plane_h, 5.0 * plane_h
    collection.objects.link(camera)
    camera.hide_set(True)  # seen head-on its frame lines would cross the face; it renders all the same
    # The scene renders through the rig's camera, at the neutral's size: F12 after Set up shows the face (the
    # start-up scene's camera looks at its cube from the side).
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = width, height
    scene.render.resolution_percentage = 100
    # Photos render true through the Standard view transform (Filmic would tone-map them).
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0

    rig_data.record(settings, model, PhotoRig.kind, stored_model_path, len(names), collection=collection, points=points_collection,
           plane=plane, mesh=None, image=image, regions_image=regions_image, camera=camera)
    sample = pathlib.Path(directory).resolve() == SAMPLE_FACES.resolve()
    settings.use_sample = sample
    if not sample:
        settings.directory = str(directory)
    PhotoRig(settings).set_points(model.neutral_points)
    set_regions_overlay(settings, settings.show_regions)
    return plane, empties
