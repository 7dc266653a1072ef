#!/usr/bin/env python3
"""The peer renderer of `guidegraph bench --peer mitsuba`: renders a scene exported by
`guidegraph export-scene --format mitsuba` with Mitsuba 3's `path` integrator and times it.

    mitsuba_peer.py EXPORT_DIR --sizes 320x180,640x360 --spp 1 --max-depth 5 --rr-depth 4
                    --renders 3 --out result.json [--image render.exr]

EXPORT_DIR holds scene.json (format "guidegraph-peer-scene", samples/cli/peer_export.h) and its
PLY meshes. The scene is loaded once (its BVH build is reported as load_s, untimed). Per size,
one warm-up render JIT-compiles the kernels (warmup_s), then --renders renders are timed, each
from mi.render() until its image is evaluated (dr.eval + dr.sync_thread): Mitsuba's render
only, without scene load or compilation. The result JSON (parsed by parsePeerResult) has
samples_per_s = width x height x spp / median_s, and cpu_median_s, the process's CPU time per
render (all threads), which a busy machine inflates less than wall time.

Rays, as `guidegraph bench` counts ours: one camera ray through each pixel centre (closest
hit), then one uniformly random direction from each hit (closest hit; the rate counts only
rays from a hit, as ours does), each batch traced by
scene.ray_intersect alone (the median of at least 5 batches after 2 warm-up ones):
camera_rays_per_s and incoherent_rays_per_s per size.

Depth: Mitsuba's max_depth counts path segments (1: emitters seen directly); the caller passes
our maxBounces + 1, and rr_depth = our rouletteDepth + 1 (docs/benchmarks.md).
"""
import argparse
import json
import os
import statistics
import sys
import time

VARIANT = "llvm_ad_rgb"


class ManifestError(Exception):
    pass


def field(obj, key, path, manifest):
    if not isinstance(obj, dict) or key not in obj:
        raise ManifestError(f"{manifest}: {path}{'.' if path else ''}{key}: missing")
    return obj[key]


def rgb(value):
    return {"type": "rgb", "value": [float(v) for v in value]}


def bsdf_of(m, path, manifest):
    base = field(m, "baseColor", path, manifest)
    metallic = float(field(m, "metallic", path, manifest))
    roughness = float(field(m, "roughness", path, manifest))
    specular = float(field(m, "specular", path, manifest))
    transmission = float(field(m, "transmission", path, manifest))
    ior = float(field(m, "ior", path, manifest))
    if transmission > 0.0:
        # Mitsuba's principled takes eta or specular, not both; glass needs its eta.
        return {"type": "principled", "base_color": rgb(base), "metallic": metallic,
                "roughness": roughness, "spec_trans": transmission,
                "eta": ior if ior > 1.0 else 1.5}
    if specular == 0.0 and metallic == 0.0:
        inner = {"type": "diffuse", "reflectance": rgb(base)}
    else:
        # Our dielectric layer has F0 = 0.04 x specularFactor; principled's F0 is
        # 0.08 x specular, so specular = 0.5 x specularFactor (0.5 is its default, F0 0.04).
        inner = {"type": "principled", "base_color": rgb(base), "metallic": metallic,
                 "roughness": roughness, "specular": min(max(0.5 * specular, 1e-3), 1.0)}
    # Our trace shades both sides of every opaque surface.
    return {"type": "twosided", "bsdf": inner}


def look_at(mi, origin, target, up):
    return mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up)


def scene_dict(mi, manifest, folder, max_depth, rr_depth):
    path = os.path.join(folder, "scene.json")
    d = {"type": "scene",
         "integrator": {"type": "path", "max_depth": max_depth, "rr_depth": rr_depth}}
    materials = field(manifest, "materials", "", path)
    for i, mesh in enumerate(field(manifest, "meshes", "", path)):
        at = f"meshes[{i}]"
        index = int(field(mesh, "material", at, path))
        if not 0 <= index < len(materials):
            raise ManifestError(f"{path}: {at}.material: {index} is not a material index")
        d[f"mesh{i}"] = {"type": "ply",
                         "filename": os.path.join(folder, field(mesh, "file", at, path)),
                         "face_normals": False,
                         "bsdf": bsdf_of(materials[index], f"materials[{index}]", path)}
    for i, e in enumerate(field(manifest, "emitters", "", path)):
        at = f"emitters[{i}]"
        kind = field(e, "type", at, path)
        if kind == "area":
            mesh = int(field(e, "mesh", at, path))
            if f"mesh{mesh}" not in d:
                raise ManifestError(f"{path}: {at}.mesh: {mesh} is not a mesh index")
            d[f"mesh{mesh}"]["emitter"] = {"type": "area",
                                           "radiance": rgb(field(e, "radiance", at, path))}
        elif kind == "directional":
            d[f"emitter{i}"] = {"type": "directional",
                                "direction": [float(v) for v in field(e, "direction", at, path)],
                                "irradiance": rgb(field(e, "irradiance", at, path))}
        elif kind == "constant":
            d[f"emitter{i}"] = {"type": "constant", "radiance": rgb(field(e, "radiance", at, path))}
        elif kind == "envmap":
            # Mitsuba's map looks at -Z at u = 0 and +X at u = 0.25, ours at -X and -Z
            # (light_sampling.glsl): 90 degrees about +Y, less our rotation of the map.
            angle = 90.0 - float(field(e, "rotationDegrees", at, path))
            d[f"emitter{i}"] = {"type": "envmap", "filename": field(e, "file", at, path),
                                "scale": float(field(e, "scale", at, path)),
                                "to_world": mi.ScalarTransform4f().rotate([0, 1, 0], angle)}
        elif kind == "point":
            d[f"emitter{i}"] = {"type": "point",
                                "position": [float(v) for v in field(e, "position", at, path)],
                                "intensity": rgb(field(e, "intensity", at, path))}
        elif kind == "spot":
            p = [float(v) for v in field(e, "position", at, path)]
            w = [float(v) for v in field(e, "direction", at, path)]
            up = [0.0, 1.0, 0.0] if abs(w[1]) < 0.9 else [1.0, 0.0, 0.0]
            cutoff = float(field(e, "cutoffDegrees", at, path))
            d[f"emitter{i}"] = {"type": "spot",
                                "to_world": look_at(mi, p, [p[k] + w[k] for k in range(3)], up),
                                "intensity": rgb(field(e, "intensity", at, path)),
                                "cutoff_angle": cutoff,
                                "beam_width": min(float(field(e, "beamWidthDegrees", at, path)),
                                                  cutoff)}
        else:
            raise ManifestError(f"{path}: {at}.type: unknown emitter type {kind!r}")
    return d


def sensor_dict(mi, manifest, path, width, height, spp):
    cam = field(manifest, "camera", "", path)
    return {"type": "perspective",
            "fov": float(field(cam, "verticalFovDegrees", "camera", path)), "fov_axis": "y",
            "to_world": look_at(mi, field(cam, "position", "camera", path),
                                field(cam, "target", "camera", path),
                                field(cam, "up", "camera", path)),
            "film": {"type": "hdrfilm", "width": width, "height": height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
            "sampler": {"type": "independent", "sample_count": spp}}


def time_rays(mi, dr, scene, sensor, width, height, repeats):
    """Median camera and incoherent closest-hit rays per second at width x height."""
    count = width * height
    index = dr.arange(mi.UInt32, count)
    centre = mi.Point2f((mi.Float(index % width) + 0.5) / width,
                        (mi.Float(index // width) + 0.5) / height)
    camera, _ = sensor.sample_ray(0.0, 0.5, centre, mi.Point2f(0.5, 0.5))
    sampler = mi.load_dict({"type": "independent"})

    def timed(rays, active):
        dr.eval(rays)
        dr.sync_thread()
        begin = time.perf_counter()
        hits = scene.ray_intersect(rays, active=active)
        dr.eval(hits.t)
        dr.sync_thread()
        return time.perf_counter() - begin, hits

    camera_s, incoherent_s = [], []
    warmup = 2  # the first compiles the kernels; rates still climb on the second
    for r in range(warmup + max(repeats, 5)):
        seconds, hits = timed(camera, mi.Bool(True))
        origins = int(dr.count(hits.is_valid())[0])  # the incoherent rays start at the hits
        sampler.seed(r, count)
        away = hits.spawn_ray(mi.warp.square_to_uniform_sphere(sampler.next_2d()))
        seconds_away, _ = timed(away, hits.is_valid())
        if r >= warmup:
            camera_s.append(seconds)
            incoherent_s.append(seconds_away)
    return count / statistics.median(camera_s), origins / statistics.median(incoherent_s)


def parse_sizes(text):
    sizes = []
    for item in filter(None, text.split(",")):
        try:
            w, h = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise SystemExit(f"mitsuba_peer: --sizes {item!r}: expected WxH")
        sizes.append((w, h))
    return sizes


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("export_dir")
    parser.add_argument("--sizes", default="320x180")
    parser.add_argument("--spp", type=int, default=1)
    parser.add_argument("--max-depth", type=int, default=5)
    parser.add_argument("--rr-depth", type=int, default=4)
    parser.add_argument("--renders", type=int, default=3)
    parser.add_argument("--out", help="result JSON (default: stdout)")
    parser.add_argument("--image", help="also write the last render of the first size (EXR)")
    args = parser.parse_args()
    manifest_path = os.path.join(args.export_dir, "scene.json")
    try:
        with open(manifest_path) as f:
            manifest = json.load(f)
    except (OSError, ValueError) as e:
        raise SystemExit(f"mitsuba_peer: {manifest_path}: {e}")
    try:
        import drjit as dr
        import mitsuba as mi
        import numpy as np
    except ImportError as e:
        raise SystemExit(f"mitsuba_peer: mitsuba is not installed in this Python ({sys.executable}):"
                         f" run scripts/setup-python.sh ({e})")
    mi.set_variant(VARIANT)
    try:
        start = time.perf_counter()
        scene = mi.load_dict(scene_dict(mi, manifest, args.export_dir, args.max_depth,
                                        args.rr_depth))
        load_s = time.perf_counter() - start
        results = []
        for index, (w, h) in enumerate(parse_sizes(args.sizes)):
            sensor = mi.load_dict(sensor_dict(mi, manifest, manifest_path, w, h, args.spp))

            def render(seed):
                begin, cpu = time.perf_counter(), time.process_time()
                image = mi.render(scene, sensor=sensor, spp=args.spp, seed=seed)
                dr.eval(image)
                dr.sync_thread()
                return time.perf_counter() - begin, time.process_time() - cpu, image

            warmup_s, _, image = render(0)
            seconds, cpu_seconds = [], []
            for r in range(args.renders):
                s, c, image = render(r + 1)
                seconds.append(s)
                cpu_seconds.append(c)
            median = statistics.median(seconds)
            camera_rays, incoherent_rays = time_rays(mi, dr, scene, sensor, w, h, args.renders)
            results.append({"width": w, "height": h, "spp": args.spp, "warmup_s": warmup_s,
                            "camera_rays_per_s": camera_rays,
                            "incoherent_rays_per_s": incoherent_rays,
                            "seconds": seconds, "median_s": median,
                            "samples_per_s": w * h * args.spp / median,
                            "cpu_seconds": cpu_seconds,
                            "cpu_median_s": statistics.median(cpu_seconds),
                            "mean_rgb": [float(v) for v in
                                         np.array(image).reshape(-1, 3).mean(axis=0)]})
            if args.image and index == 0:
                mi.util.write_bitmap(args.image, image)
    except ManifestError as e:
        raise SystemExit(f"mitsuba_peer: {e}")
    out = {"renderer": f"mitsuba {mi.__version__}", "variant": VARIANT,
           "threads": dr.thread_count() if hasattr(dr, "thread_count") else os.cpu_count(),
           "max_depth": args.max_depth, "rr_depth": args.rr_depth, "load_s": load_s,
           "results": results}
    text = json.dumps(out, indent=2) + "\n"
    if args.out:
        tmp = args.out + ".tmp"
        with open(tmp, "w") as f:
            f.write(text)
        os.replace(tmp, args.out)
    else:
        sys.stdout.write(text)


if __name__ == "__main__":
    main()
