"""The rig in Blender's data: an image plane showing the synthesized image, one empty per feature point on
its surface, and a camera framing it. Image coordinates (x right, y down, pixel centres at integers, as the
native module takes them) map to the plane's local XY (y up); the plane is rig_maths.PLANE_HEIGHT tall (the
coordinate maths is Blender-free, in rig_maths)."""
import math
import pathlib

import bpy
import numpy as np
from mathutils import Matrix, Vector

from .rig_maths import grid_rest_positions, image_to_local, local_to_image, plane_size, region_pixels

COLLECTION = "FaceSynth"
POINT_PROPERTY = "facesynth_point"  # an empty's point index
SAMPLE_FACES = pathlib.Path(__file__).parent / "sample_faces"  # bundled by scripts/package-addon
MESH_CELL = 8          # pixels per quad of the plane (the mesh post-warp bends it)
MESH_MAX_CELLS = 256
EMPTY_SIZE = 0.012                   # of the plane's height: a dot over an eye corner, easy to pick


def point_empties(settings):
    """The rig's empties in point order (None where one is missing)."""
    found = [None] * settings.point_count
    if settings.points is not None:
        for obj in settings.points.objects:
            index = obj.get(POINT_PROPERTY)
            if isinstance(index, int) and 0 <= index < settings.point_count:
                found[index] = obj
    return found


def has_rig(scene):
    return scene.facesynth.point_count > 0


def problem(scene):
    """Why the scene's rig cannot synthesize (a message for the panel), or None."""
    settings = scene.facesynth
    if not has_rig(scene):
        return None
    if settings.rig_kind == "MESH":
        from . import mesh_rig
        text = mesh_rig.problem(scene)
        if text:
            return text
    elif settings.plane is None or scene.objects.get(settings.plane.name) != settings.plane:
        return "The image plane was deleted: undo, or press Set up again"
    if settings.image is None:
        return "The synthesized image was deleted: press Set up again"
    missing = [i for i, obj in enumerate(point_empties(settings))
               if obj is None or scene.objects.get(obj.name) != obj]
    if missing:
        shown = ", ".join(str(i) for i in missing[:6]) + (" ..." if len(missing) > 6 else "")
        return f"{len(missing)} feature point empties are missing (points {shown}): undo, or press Set up again"
    return None


def read_points(scene, depsgraph=None):
    """The empties' positions as (N, 2) image coordinates (mesh rigs: (N, 3) in the mesh's frame). With a
    depsgraph, its evaluated objects (during a render the animated positions live there, not on the original
    objects)."""
    settings = scene.facesynth
    if settings.rig_kind == "MESH":
        from . import mesh_rig
        return mesh_rig.read_points(scene, depsgraph)

    def evaluated(obj):
        return obj.evaluated_get(depsgraph) if depsgraph is not None else obj

    to_plane = evaluated(settings.plane).matrix_world.inverted()
    local = np.array([(to_plane @ evaluated(obj).matrix_world.translation)[:2]
                      for obj in point_empties(settings)], dtype=np.float64)
    return local_to_image(local, settings.width, settings.height)


def set_points(settings, points, keyframe_frame=None):
    """Moves the empties to (N, 2) image coordinates (in the plane's space; mesh rigs: (N, 3) in the mesh's);
    keyframes them when asked."""
    if settings.rig_kind == "MESH":
        from . import mesh_rig
        return mesh_rig.set_points(settings, points, keyframe_frame)
    local = image_to_local(np.asarray(points, dtype=np.float64), settings.width, settings.height)
    for obj, (x, y) in zip(point_empties(settings), local):
        obj.matrix_parent_inverse = Matrix.Identity(4)
        obj.location = (x, y, 0.0)
        if keyframe_frame is not None:
            obj.keyframe_insert("location", frame=keyframe_frame)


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


def rest_positions(settings):
    """The plane's vertices before any mesh post-warp, as (V, 2) image coordinates (the neutral's frame)."""
    return grid_rest_positions(settings.grid_columns, settings.grid_rows, settings.width, settings.height)


def deform_plane(settings, positions):
    """Moves the plane's vertices to (V, 2) image coordinates (rest_positions' order), on the plane (z = 0)."""
    mesh = settings.plane.data
    local = image_to_local(positions, settings.width, settings.height)
    co = np.zeros((len(local), 3), np.float32)
    co[:, :2] = local
    if len(mesh.vertices) != len(co):
        raise RuntimeError(f"the plane's mesh '{mesh.name}' has {len(mesh.vertices)} vertices, the rig "
                           f"{len(co)}: it was edited; press Set up again")
    mesh.vertices.foreach_set("co", co.ravel())
    mesh.update()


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


def remove(scene):
    """Deletes the scene's rig (before a new Set up replaces it); a mesh rig's mesh stays, without the
    rig's modifiers."""
    from . import mesh_rig  # (mesh_rig builds on this module)
    settings = scene.facesynth
    if settings.rig_kind == "MESH" and settings.mesh is not None:
        mesh_rig.remove_modifiers(settings.mesh)
    for obj in [settings.camera, settings.plane] + list(settings.points.objects if settings.points else []):
        if obj is not None:
            bpy.data.objects.remove(obj)
    for collection in (settings.points, settings.collection):
        if collection is not None:
            bpy.data.collections.remove(collection)
    settings.point_count = 0


def new_empty(name, index, parent, size, collection):
    """A feature point's empty: a sphere drawn in front, carrying its point index, parented."""
    empty = bpy.data.objects.new(name, None)
    empty.empty_display_type = "SPHERE"
    empty.empty_display_size = size
    empty.show_in_front = True
    empty[POINT_PROPERTY] = index
    empty.parent = parent
    collection.objects.link(empty)
    return empty


def record(settings, model, kind, stored_model_path, point_count, **objects):
    """Points the scene's settings at a new rig (`objects`: collection, points, plane, mesh, image, ...) and
    its model: size, poses, neutral and the detail defaults of the model's kind."""
    settings.rig_kind = kind
    for name, value in objects.items():
        setattr(settings, name, value)
    settings.model_path = stored_model_path
    height, width, _ = model.shape
    settings.width, settings.height = width, height
    settings.poses.clear()
    for name in model.prototype_names:
        settings.poses.add().name = name
    settings.neutral = model.neutral
    for name, value in model.recommended_options.items():
        setattr(settings, name, value)
    settings.point_count = point_count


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
    """Creates the rig for `model` in the context's scene, at the 3D cursor (or in front of whatever stands
    there), standing upright facing the front view (-Y), and points the scene's settings at it."""
    scene = context.scene
    settings = scene.facesynth
    if has_rig(scene):
        remove(scene)
    height, width, _ = model.shape
    plane_w, plane_h = plane_size(width, height)

    collection = bpy.data.collections.new(COLLECTION)
    scene.collection.children.link(collection)
    points_collection = bpy.data.collections.new("FaceSynth Points")
    collection.children.link(points_collection)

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
        empty = new_empty(f"FP.{index:02d}.{name}", index, plane, empty_size, points_collection)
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

    record(settings, model, "PHOTO", stored_model_path, len(names), collection=collection, points=points_collection,
           plane=plane, mesh=None, image=image, regions_image=regions_image, camera=camera)
    sample = pathlib.Path(directory).resolve() == SAMPLE_FACES.resolve()
    settings.use_sample = sample
    if not sample:
        settings.directory = str(directory)
    set_points(settings, model.neutral_points)
    set_regions_overlay(settings, settings.show_regions)
    return plane, empties


def frame_in_viewports(context, target, texture=True):
    """In the UI: each 3D viewport shows the new rig's `target` (the plane, or the mesh) from the front,
    framed as View Selected does, in Solid shading — the photo plane with flat light and texture colour, a
    mesh with the studio light its relief needs — no parent lines, and the sidebar on the FaceSynth tab."""
    for obj in context.view_layer.objects:
        obj.select_set(False)
    target.select_set(True)
    context.view_layer.objects.active = target
    smooth_view = context.preferences.view.smooth_view
    context.preferences.view.smooth_view = 0  # framed at once, not animated over the next redraws
    try:
        _frame(context, texture)
    finally:
        context.preferences.view.smooth_view = smooth_view
    tries = iter(range(20))  # a second at most
    bpy.app.timers.register(lambda: 0.05 if _show_facesynth_tab() and next(tries, None) is not None else None,
                            first_interval=0.05)
    if texture:
        target.select_set(False)  # a selected plane draws an orange outline over the photo's edge


def _show_facesynth_tab():
    """Turns every 3D viewport's sidebar to the FaceSynth tab (4.x: Region.active_panel_category; 3.4 has no
    API for it). Returns whether a sidebar is not there yet: one just opened knows its tabs only once drawn."""
    pending = False
    for window in bpy.context.window_manager.windows:
        for area in window.screen.areas:
            sidebar = next((r for r in area.regions if r.type == "UI"), None) if area.type == "VIEW_3D" else None
            if sidebar is None or not hasattr(sidebar, "active_panel_category"):
                continue
            try:
                sidebar.active_panel_category = "FaceSynth"
            except (TypeError, AttributeError, ValueError):
                pass
            if sidebar.active_panel_category != "FaceSynth":
                pending = True
                area.tag_redraw()
    return pending


def _frame(context, texture):
    for window in context.window_manager.windows:
        for area in window.screen.areas:
            if area.type != "VIEW_3D":
                continue
            space = area.spaces.active
            space.shading.type = "SOLID"
            space.shading.light = "FLAT" if texture else "STUDIO"
            space.shading.color_type = "TEXTURE" if texture else "MATERIAL"
            space.overlay.show_relationship_lines = False
            space.show_region_ui = True
            region = next((r for r in area.regions if r.type == "WINDOW"), None)
            area.tag_redraw()
            if region is None:
                continue
            with context.temp_override(window=window, area=area, region=region):
                bpy.ops.view3d.view_axis(type="FRONT")
                bpy.ops.view3d.view_selected()
