"""An independent evaluation set for `auface fit`, step 2 of 3: render make_set.py's samples
with Blender Cycles (path tracing, a perspective camera, subsurface skin with specular
highlights from the model's per-vertex albedo, an area key light and a fill, a coloured
background), and write the exact 68 landmarks of each render.

  blender -b -P tools/blender_eval/render_set.py -- evalset/ [--samples 48]

Writes evalset/<name>/{image.png, image.pts, camera.json}. The scene is in metres (model
centimetres x 0.01); the camera looks down -Z with +Y up, which is the model's own frame
(x right, y up, z toward the viewer), so the head pose convention is auface's
(docs/render.md: R = Rz(roll) Rx(pitch) Ry(yaw) about the landmarks' centroid).
"""
import json
import math
import os
import sys

import bpy
import numpy as np


def rotation(pitch, yaw, roll):
    cx, sx, cy, sy, cz, sz = math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw), math.cos(roll), math.sin(roll)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ rx @ ry


def read_obj_vertices(path):
    return np.array([[float(x) for x in line.split()[1:4]] for line in open(path) if line.startswith("v ")])


def reset_scene():
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.film_transparent = False
    return scene


def skin_material(job):
    mat = bpy.data.materials.new("skin")
    mat.use_nodes = True
    nodes, links = mat.node_tree.nodes, mat.node_tree.links
    bsdf = nodes["Principled BSDF"]
    attr = nodes.new("ShaderNodeVertexColor")
    attr.layer_name = "albedo"
    links.new(attr.outputs["Color"], bsdf.inputs["Base Color"])
    links.new(attr.outputs["Color"], bsdf.inputs["Subsurface Color"])
    bsdf.inputs["Subsurface"].default_value = job["subsurface"]
    bsdf.inputs["Subsurface Radius"].default_value = (0.004, 0.0015, 0.0008)  # metres: red scatters farthest
    bsdf.inputs["Roughness"].default_value = 0.45
    bsdf.inputs["Specular"].default_value = 0.5
    return mat


def render_job(out_dir, meta, albedo, job, samples):
    scene = reset_scene()
    size = int(meta["size"])
    scene.render.resolution_x = scene.render.resolution_y = size
    scene.render.resolution_percentage = 100
    scene.cycles.samples = samples
    scene.cycles.use_denoising = False  # Debian builds Cycles without OpenImageDenoise
    V = read_obj_vertices(os.path.join(out_dir, job["mesh"]))
    lm = np.array(meta["ibug68"])
    c = V[lm].mean(axis=0)
    R = rotation(math.radians(job["pitch_deg"]), math.radians(job["yaw_deg"]), math.radians(job["roll_deg"]))
    P = ((V - c) @ R.T + c) * 0.01  # posed, metres
    mesh = bpy.data.meshes.new("face")
    mesh.from_pydata(P.tolist(), [], [tuple(int(i) for i in t) for t in meta["triangles"]])
    mesh.update()
    tint = np.array(job["skin_rgb"]) / np.array([0.8, 0.55, 0.42])
    lin = np.clip(albedo * tint, 0, 1) ** 2.2  # the model's albedo is sRGB-encoded
    col = mesh.color_attributes.new("albedo", "FLOAT_COLOR", "POINT")
    for i, v in enumerate(lin):
        col.data[i].color = (float(v[0]), float(v[1]), float(v[2]), 1.0)
    for poly in mesh.polygons:
        poly.use_smooth = True
    obj = bpy.data.objects.new("face", mesh)
    scene.collection.objects.link(obj)
    obj.data.materials.append(skin_material(job))
    # Camera: the landmarks' extent fills face_fill of the image; the face's centre sits
    # `shift` (image fractions) off the optical axis.
    f_px = job["focal_mm"] / 36.0 * size
    extent = (V[lm, 1].max() - V[lm, 1].min()) * 0.01
    d = f_px * extent / (job["face_fill"] * size)
    cm = c * 0.01
    du, dv = job["shift"]
    cam_pos = np.array([cm[0] - du * size * d / f_px, cm[1] + dv * size * d / f_px, cm[2] + d])
    cam_data = bpy.data.cameras.new("cam")
    cam_data.lens = job["focal_mm"]
    cam_data.sensor_width = 36.0
    cam_data.sensor_fit = "HORIZONTAL"
    cam_data.clip_start = 0.01
    cam = bpy.data.objects.new("cam", cam_data)
    cam.location = cam_pos.tolist()
    scene.collection.objects.link(cam)
    scene.camera = cam
    # Lights: an area key light and a weaker fill from the other side, both aimed at the face.
    for name, direction, power, size_m in (("key", job["key_light"], job["key_power"], 0.3),
                                           ("fill", [-job["key_light"][0], 0.1, 1.0], job["fill_power"], 0.6)):
        ld = bpy.data.lights.new(name, "AREA")
        ld.energy = power * 0.03
        ld.size = size_m
        lo = bpy.data.objects.new(name, ld)
        dirv = np.array(direction, dtype=float)
        pos = cm + 0.6 * dirv / np.linalg.norm(dirv)
        lo.location = pos.tolist()
        lo.rotation_mode = "QUATERNION"
        from mathutils import Vector
        lo.rotation_quaternion = Vector((cm - pos).tolist()).to_track_quat("-Z", "Y")
        scene.collection.objects.link(lo)
    world = bpy.data.worlds.new("world")
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (*job["background"], 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    scene.world = world
    d_out = os.path.join(out_dir, job["name"])
    scene.render.filepath = os.path.join(d_out, "image.png")
    bpy.ops.render.render(write_still=True)
    # The exact landmarks: the pinhole's projection of the posed landmark vertices
    # (continuous pixels from the top-left corner, y down: auface's frame).
    Q = P[lm] - cam_pos
    u = size / 2 + f_px * Q[:, 0] / (-Q[:, 2])
    v = size / 2 - f_px * Q[:, 1] / (-Q[:, 2])
    with open(os.path.join(d_out, "image.pts"), "w") as fp:
        fp.write("version: 1\nn_points: 68\n{\n")
        for x, y in zip(u, v):
            fp.write("%.4f %.4f\n" % (x, y))
        fp.write("}\n")
    with open(os.path.join(d_out, "camera.json"), "w") as fp:
        json.dump({"focal_px": f_px, "focal_35mm_diagonal": f_px * 43.2666 / math.hypot(size, size),
                   "distance_cm": d * 100, "principal_point": [size / 2, size / 2]}, fp)


def main():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    if not argv:
        sys.exit("render_set: usage: blender -b -P tools/blender_eval/render_set.py -- SET_DIR [--samples N]")
    out_dir = argv[0]
    samples = int(argv[argv.index("--samples") + 1]) if "--samples" in argv else 48
    meta = json.load(open(os.path.join(out_dir, "jobs.json")))
    albedo = np.load(os.path.join(out_dir, "albedo.npy"))
    for job in meta["jobs"]:
        render_job(out_dir, meta, albedo, job, samples)
        print("render_set: rendered", job["name"], flush=True)


main()
