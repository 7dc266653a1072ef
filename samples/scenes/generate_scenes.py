#!/usr/bin/env python3
"""Writes the project's procedural test scenes: glTF 2.0 files (+ .bin, + PNG) and their scene
descriptions, all under samples/scenes/.

    python3 samples/scenes/generate_scenes.py [--out DIR]

Deterministic (the same bytes on every run and machine) and stdlib only. Units are metres, +Y
is up. Every surface is a flat quad with its own vertices, wound counter-clockwise seen from
the side its normal points to (glTF's front face), normals facing into the rooms.

  ajar-door         Veach's two rooms joined by a door left ajar; the only light is in the far
                    room, out of sight of the camera room, which is lit only through the gap.
  cornell-indirect  a Cornell box whose light faces the ceiling: everything is lit by the
                    bright ceiling patch above it, i.e. indirectly.
  glossy-floor      a room with a glossy, normal-mapped floor reflecting the patch that the
                    sun lights on a wall through a roof opening.
  sliver-room       a BVH stress scene: a closed room whose every surface is tessellated into
                    long thin triangles (aspect ratio 100-1000) that run diagonal to the axes,
                    so their bounding boxes overlap heavily (the worst case of object-split SAH).
"""

import argparse
import json
import math
import os
import struct
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))

# --- small vector helpers -------------------------------------------------------------------


def add(a, b):
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def mul(a, s):
    return [a[0] * s, a[1] * s, a[2] * s]


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def normalize(a):
    n = math.sqrt(dot(a, a))
    return [a[0] / n, a[1] / n, a[2] / n]


def rot_y(p, angle, pivot):
    """Rotates p about the vertical axis through pivot by angle (radians, counter-clockwise
    seen from above, i.e. +X turns towards -Z)."""
    c, s = math.cos(angle), math.sin(angle)
    x, z = p[0] - pivot[0], p[2] - pivot[2]
    return [pivot[0] + c * x + s * z, p[1], pivot[2] - s * x + c * z]


def r6(v):
    """Rounds to 6 decimals so that the JSON is short and the same on every platform."""
    return float('%.6g' % v) if v != 0 else 0.0


# --- geometry -------------------------------------------------------------------------------


class Mesh:
    """Triangles of one material: flat quads, each with its own four vertices."""

    def __init__(self, name, material, uv_scale=1.0, tangents=False):
        self.name = name
        self.material = material
        self.uv_scale = uv_scale
        self.tangents = tangents
        self.positions, self.normals, self.uvs, self.tans, self.indices = [], [], [], [], []

    def quad(self, corners, normal):
        """corners: four points of a planar convex quad in order around it; normal: the side
        that is to be its front. The winding is fixed up to be counter-clockwise seen from
        there."""
        normal = normalize(normal)
        if dot(cross(sub(corners[1], corners[0]), sub(corners[2], corners[0])), normal) < 0:
            corners = [corners[0], corners[3], corners[2], corners[1]]
        # Planar UVs: u along a tangent in the quad's plane, v along -bitangent (glTF's v grows
        # downwards in the image, the normal map's +Y is up: bitangent = -dP/dv).
        if abs(normal[1]) > 0.9:
            t = [1.0, 0.0, 0.0]
        else:
            t = normalize(cross([0.0, 1.0, 0.0], normal))  # horizontal, in the plane
        b = cross(normal, t)  # glTF bitangent with w = +1
        base = len(self.positions)
        for c in corners:
            self.positions.append([r6(x) for x in c])
            self.normals.append([r6(x) for x in normal])
            self.uvs.append([r6(dot(c, t) / self.uv_scale), r6(-dot(c, b) / self.uv_scale)])
            self.tans.append([r6(t[0]), r6(t[1]), r6(t[2]), 1.0])
        self.indices += [base, base + 1, base + 2, base, base + 2, base + 3]

    def rect(self, axis, value, lo, hi, facing):
        """Axis-aligned rectangle in the plane coordinate[axis] = value spanning lo..hi in the
        other two coordinates (in x, y, z order), front facing towards sign(facing)."""
        a, b = [i for i in range(3) if i != axis]
        corners = []
        for ua, ub in ((lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])):
            p = [0.0, 0.0, 0.0]
            p[axis], p[a], p[b] = value, ua, ub
            corners.append(p)
        n = [0.0, 0.0, 0.0]
        n[axis] = 1.0 if facing > 0 else -1.0
        self.quad(corners, n)

    def box(self, lo, hi, inward=False, transform=None, skip=()):
        """Axis-aligned box (optionally mapped through transform, a rigid motion); faces point
        outwards, or inwards for a room. skip: faces to leave out, e.g. '-y'."""
        f = transform or (lambda p: p)
        centre = f(mul(add(lo, hi), 0.5))
        for axis, name in ((0, 'x'), (1, 'y'), (2, 'z')):
            a, b = [i for i in range(3) if i != axis]
            for side, sign in ((lo, '-'), (hi, '+')):
                if sign + name in skip:
                    continue
                corners = []
                for ua, ub in ((lo[a], lo[b]), (hi[a], lo[b]), (hi[a], hi[b]), (lo[a], hi[b])):
                    p = [0.0, 0.0, 0.0]
                    p[axis], p[a], p[b] = side[axis], ua, ub
                    corners.append(f(p))
                face_centre = mul(add(corners[0], corners[2]), 0.5)
                out = sub(face_centre, centre)
                n = normalize(cross(sub(corners[1], corners[0]), sub(corners[2], corners[0])))
                if dot(n, out) < 0:
                    n = mul(n, -1.0)
                self.quad(corners, mul(n, -1.0) if inward else n)

    def triangle_count(self):
        return len(self.indices) // 3


# --- glTF writer ----------------------------------------------------------------------------


def material(name, base, roughness=0.9, metallic=0.0, emissive=None, strength=1.0,
             double_sided=True, normal_texture=None, normal_scale=1.0):
    m = {
        'name': name,
        'pbrMetallicRoughness': {
            'baseColorFactor': [base[0], base[1], base[2], 1.0],
            'metallicFactor': metallic,
            'roughnessFactor': roughness,
        },
        'doubleSided': double_sided,
    }
    if emissive is not None:
        m['emissiveFactor'] = emissive
        if strength != 1.0:
            m['extensions'] = {'KHR_materials_emissive_strength': {'emissiveStrength': strength}}
    if normal_texture is not None:
        m['normalTexture'] = {'index': normal_texture, 'scale': normal_scale}
    return m


def write_gltf(folder, name, meshes, materials, images=(), generator_note=''):
    """Writes folder/name.gltf + folder/name.bin. images: (file name, PNG bytes) pairs, each
    becoming one texture with a repeating, linearly filtered sampler."""
    os.makedirs(folder, exist_ok=True)
    blob = bytearray()
    buffer_views, accessors, gltf_meshes, nodes = [], [], [], []

    def view(data, target):
        while len(blob) % 4:
            blob.append(0)
        buffer_views.append({'buffer': 0, 'byteOffset': len(blob), 'byteLength': len(data),
                             'target': target})
        blob.extend(data)
        return len(buffer_views) - 1

    def vec_accessor(rows, kind, with_bounds=False):
        n = len(rows[0])
        data = b''.join(struct.pack('<%df' % n, *r) for r in rows)
        acc = {'bufferView': view(data, 34962), 'componentType': 5126, 'count': len(rows),
               'type': kind}
        if with_bounds:
            acc['min'] = [min(r[i] for r in rows) for i in range(n)]
            acc['max'] = [max(r[i] for r in rows) for i in range(n)]
        accessors.append(acc)
        return len(accessors) - 1

    for mesh in meshes:
        if not mesh.indices:
            continue
        attributes = {
            'POSITION': vec_accessor(mesh.positions, 'VEC3', True),
            'NORMAL': vec_accessor(mesh.normals, 'VEC3'),
            'TEXCOORD_0': vec_accessor(mesh.uvs, 'VEC2'),
        }
        if mesh.tangents:
            attributes['TANGENT'] = vec_accessor(mesh.tans, 'VEC4')
        big = len(mesh.positions) > 65535
        data = struct.pack('<%d%s' % (len(mesh.indices), 'I' if big else 'H'), *mesh.indices)
        accessors.append({'bufferView': view(data, 34963),
                          'componentType': 5125 if big else 5123,
                          'count': len(mesh.indices), 'type': 'SCALAR'})
        gltf_meshes.append({'name': mesh.name, 'primitives': [
            {'attributes': attributes, 'indices': len(accessors) - 1,
             'material': mesh.material, 'mode': 4}]})
        nodes.append({'name': mesh.name, 'mesh': len(gltf_meshes) - 1})

    doc = {
        'asset': {'version': '2.0',
                  'generator': 'guidegraph samples/scenes/generate_scenes.py',
                  'copyright': 'generated by the guidegraph project' +
                               (': ' + generator_note if generator_note else '')},
        'scene': 0,
        'scenes': [{'name': name, 'nodes': list(range(len(nodes)))}],
        'nodes': nodes,
        'meshes': gltf_meshes,
        'materials': materials,
        'accessors': accessors,
        'bufferViews': buffer_views,
        'buffers': [{'uri': name + '.bin', 'byteLength': len(blob)}],
    }
    if any('extensions' in m for m in materials):
        doc['extensionsUsed'] = ['KHR_materials_emissive_strength']
    if images:
        doc['images'] = [{'uri': f} for f, _ in images]
        doc['samplers'] = [{'magFilter': 9729, 'minFilter': 9729, 'wrapS': 10497, 'wrapT': 10497}]
        doc['textures'] = [{'sampler': 0, 'source': i} for i in range(len(images))]
        for f, data in images:
            with open(os.path.join(folder, f), 'wb') as out:
                out.write(data)
    with open(os.path.join(folder, name + '.bin'), 'wb') as out:
        out.write(bytes(blob))
    with open(os.path.join(folder, name + '.gltf'), 'w') as out:
        json.dump(doc, out, indent=1, sort_keys=False)
        out.write('\n')
    return sum(m.triangle_count() for m in meshes)


SCENE_SCHEMA = '../../docs/schema/scene.schema.json'


def write_description(path, doc):
    # "$schema" first, so editors validate the file (docs/schema, `guidegraph passes --json-schema`).
    doc = {'$schema': SCENE_SCHEMA, **{k: v for k, v in doc.items() if k != '$schema'}}
    with open(path, 'w') as out:
        out.write(format_json(doc))
        out.write('\n')


def format_json(doc, indent=0):
    """JSON with short arrays of numbers on one line, as the hand-written descriptions are."""
    pad = '  ' * indent
    if isinstance(doc, dict):
        items = ['%s  %s: %s' % (pad, json.dumps(k), format_json(v, indent + 1))
                 for k, v in doc.items()]
        return '{\n' + ',\n'.join(items) + '\n' + pad + '}'
    if isinstance(doc, list):
        if all(isinstance(v, (int, float)) for v in doc):
            return '[' + ', '.join(json.dumps(v) for v in doc) + ']'
        if all(isinstance(v, dict) and all(isinstance(x, (int, float, list)) for x in v.values())
               for v in doc):
            return '[\n' + ',\n'.join(pad + '  ' + json.dumps(v) for v in doc) + '\n' + pad + ']'
        return '[\n' + ',\n'.join(pad + '  ' + format_json(v, indent + 1) for v in doc) + \
            '\n' + pad + ']'
    return json.dumps(doc)


# --- PNG writer and the procedural normal map -----------------------------------------------


def png_rgb(width, height, pixel):
    """8-bit RGB PNG; pixel(x, y) -> (r, g, b) in 0..255. Row 0 is the top of the image."""
    def chunk(kind, body):
        return (struct.pack('>I', len(body)) + kind + body +
                struct.pack('>I', zlib.crc32(kind + body) & 0xffffffff))
    raw = bytearray()
    for y in range(height):
        raw.append(0)  # filter: none
        for x in range(width):
            raw.extend(pixel(x, y))
    header = struct.pack('>IIBBBBB', width, height, 8, 2, 0, 0, 0)
    return (b'\x89PNG\r\n\x1a\n' + chunk(b'IHDR', header) +
            chunk(b'IDAT', zlib.compress(bytes(raw), 9)) + chunk(b'IEND', b''))


def smoothstep(a, b, x):
    t = min(max((x - a) / (b - a), 0.0), 1.0)
    return t * t * (3.0 - 2.0 * t)


def tile_hash(i, j, k):
    """Deterministic pseudo-random number in [-1, 1] for tile (i, j), stream k."""
    h = (i * 73856093) ^ (j * 19349663) ^ (k * 83492791)
    h = (h ^ (h >> 13)) * 1274126177 & 0xffffffff
    h ^= h >> 16
    return (h & 0xffff) / 32767.5 - 1.0


def floor_normal_map(size=256, tiles=4, strength=2.0):
    """Tangent-space normal map of a tiled floor: tiles with bevelled edges and grout lines,
    each tile slightly tilted, plus gentle periodic bumps. The height field wraps, so the
    texture repeats seamlessly."""
    cell = size // tiles
    grout, bevel = 2.0, 7.0

    def height(x, y):
        x %= size
        y %= size
        i, j = x // cell, y // cell
        lx, ly = x - i * cell + 0.5, y - j * cell + 0.5
        edge = min(lx, ly, cell - lx, cell - ly)
        h = smoothstep(grout, grout + bevel, edge)
        h += 0.004 * (tile_hash(i, j, 1) * (lx - cell / 2) + tile_hash(i, j, 2) * (ly - cell / 2)) \
            * min(1.0, h * 4.0)
        w = 2.0 * math.pi / size
        h += 0.35 * (math.sin(3 * w * x + 0.7) * math.sin(2 * w * y + 1.3) +
                     0.5 * math.sin(5 * w * (x + y) + 0.2))
        return h

    heights = [[height(x, y) for x in range(size)] for y in range(size)]

    def pixel(x, y):
        dhdx = (heights[y][(x + 1) % size] - heights[y][(x - 1) % size]) * 0.5
        dhdrow = (heights[(y + 1) % size][x] - heights[(y - 1) % size][x]) * 0.5
        # Tangent space: +X along u (columns), +Y up in the image (towards row 0).
        n = normalize([-strength * dhdx, strength * dhdrow, 1.0])
        return tuple(int(round((c * 0.5 + 0.5) * 255.0)) for c in n)

    return png_rgb(size, size, pixel)


# --- scenes ---------------------------------------------------------------------------------

WHITE = [0.75, 0.75, 0.75]


def ajar_door(out):
    """Two 5 x 4 x 2.6 m rooms side by side along X, a 10 cm wall between them at x = 0 with a
    1 x 2.1 m doorway (z in [-0.5, 0.5]). The door is hinged at z = -0.5 on the far-room side of
    the wall and opened 5.5 degrees into the far room, leaving a wedge-shaped gap of 9.6 cm at its
    free edge. The light is a panel on the far-room face of the dividing wall, beside the gap,
    facing into the far room: no straight line joins it to any point of the camera room, so the
    camera room is lit only by light that bounced in the far room and came through the gap."""
    folder = os.path.join(out, 'ajar-door')
    half_t, door_w, door_h, room_h = 0.05, 1.0, 2.1, 2.6
    x0, x1, z0, z1, e = -5.0, 5.0, -2.0, 2.0, 0.02
    walls = Mesh('rooms', 0)
    # The enclosing box, faces inwards, each face 2 cm larger than the room so that the edges
    # overlap instead of meeting in cracks.
    walls.rect(1, 0.0, [x0 - e, z0 - e], [x1 + e, z1 + e], +1)            # floor
    walls.rect(1, room_h, [x0 - e, z0 - e], [x1 + e, z1 + e], -1)         # ceiling
    walls.rect(0, x0, [-e, z0 - e], [room_h + e, z1 + e], +1)             # near end wall
    walls.rect(0, x1, [-e, z0 - e], [room_h + e, z1 + e], -1)             # far end wall
    walls.rect(2, z0, [x0 - e, -e], [x1 + e, room_h + e], +1)             # side walls
    walls.rect(2, z1, [x0 - e, -e], [x1 + e, room_h + e], -1)
    # The dividing wall: two piers and a lintel, solid boxes overlapping each other and the
    # room's faces.
    dz = door_w / 2
    walls.box([-half_t, -e, z0 - e], [half_t, room_h + e, -dz])
    walls.box([-half_t, -e, dz], [half_t, room_h + e, z1 + e])
    walls.box([-half_t, door_h, -dz - e], [half_t, room_h + e, dz + e])
    # The door: 4 cm thick, from the floor to the ceiling (so that no light passes over it
    # behind the lintel), 6 cm longer than the doorway behind the hinge, which is at the
    # doorway's z = -0.5 edge on the far-room face of the wall. Opened 5.5 degrees, its free
    # edge stands 9.6 cm from the jamb: the gap.
    angle = math.radians(5.5)
    hinge = [half_t, 0.0, -dz]
    door = Mesh('door', 1)
    door.box([half_t, 0.0, -dz - 0.06], [half_t + 0.04, room_h + e, -dz + door_w],
             transform=lambda p: rot_y(p, angle, hinge))
    # The light: a 1.0 x 1.4 m panel 1 cm in front of the dividing wall in the far room, from
    # z = 0.75 to 1.75 (the gap is at z = 0.5), facing +X. One-sided emission (doubleSided
    # false): its back, towards the wall, is dark.
    light = Mesh('light', 2)
    light.rect(0, half_t + 0.01, [0.7, 0.75], [2.1, 1.75], +1)
    materials = [
        material('walls', WHITE, roughness=1.0),
        material('door', [0.7, 0.7, 0.7], roughness=1.0),
        material('light', [0.0, 0.0, 0.0], roughness=1.0, emissive=[1.0, 0.9, 0.75],
                 strength=150.0, double_sided=False),
    ]
    tris = write_gltf(folder, 'ajar-door', [walls, door, light], materials)
    cam = {'position': [-3.6, 1.45, -1.45], 'target': [0.0, 0.8, 0.55], 'up': [0, 1, 0],
           'verticalFovDegrees': 62}
    write_description(os.path.join(out, 'ajar-door.scene.json'), {
        'gltf': 'ajar-door/ajar-door.gltf',
        'description': 'Veach\'s ajar door (generated): two closed rooms joined by a doorway '
                       'whose door is opened 5.5 degrees (a 9.6 cm gap). The only light is a '
                       'panel in the far room beside the gap, invisible from the camera room, '
                       'which is lit only by light that bounced through the gap.',
        'camera': cam,
        'cameraPath': [
            {'time': 0.0, 'position': cam['position'], 'target': cam['target']},
            {'time': 1.0, 'position': [-3.45, 1.5, -1.3], 'target': [0.0, 0.85, 0.55]},
            {'time': 2.0, 'position': [-3.3, 1.5, -1.15], 'target': [0.0, 0.8, 0.45]},
        ],
    })
    return tris


def cornell_indirect(out):
    """A 3.2 x 2.4 x 2.4 m Cornell box (open at the front, red left wall, green right wall)
    with two white boxes; the light is a 0.8 x 0.8 m quad 18 cm under the ceiling whose front
    (its only emitting side) faces the ceiling. Its underside is a white diffuse surface."""
    folder = os.path.join(out, 'cornell-indirect')
    w, h, d, e = 1.6, 2.4, 1.2, 0.02  # half width, height, half depth
    white, red, green = Mesh('white', 0), Mesh('red', 1), Mesh('green', 2)
    white.rect(1, 0.0, [-w - e, -d - e], [w + e, d], +1)                  # floor
    white.rect(1, h, [-w - e, -d - e], [w + e, d], -1)                    # ceiling
    white.rect(2, -d, [-w - e, -e], [w + e, h + e], +1)                   # back wall
    red.rect(0, -w, [-e, -d - e], [h + e, d], +1)                         # left wall
    green.rect(0, w, [-e, -d - e], [h + e, d], -1)                        # right wall
    # Tall box at the back left, short box at the front right, both turned.
    tall_c, short_c = [-0.6, 0.0, -0.35], [0.65, 0.0, 0.35]
    white.box([tall_c[0] - 0.36, 0.0, tall_c[2] - 0.36], [tall_c[0] + 0.36, 1.45, tall_c[2] + 0.36],
              transform=lambda p: rot_y(p, math.radians(17.0), tall_c), skip=('-y',))
    white.box([short_c[0] - 0.36, 0.0, short_c[2] - 0.36], [short_c[0] + 0.36, 0.72, short_c[2] + 0.36],
              transform=lambda p: rot_y(p, math.radians(-18.0), short_c), skip=('-y',))
    light = Mesh('light', 3)
    ly = h - 0.18
    light.rect(1, ly, [-0.4, -0.4], [0.4, 0.4], +1)  # emits upwards only
    materials = [
        material('white', [0.73, 0.71, 0.68], roughness=1.0),
        material('red', [0.63, 0.065, 0.05], roughness=1.0),
        material('green', [0.14, 0.45, 0.091], roughness=1.0),
        # Front (up) side emits; the back is not emissive (doubleSided false) but reflects
        # like the white walls, so the quad also shades the floor under it.
        material('light-facing-ceiling', [0.73, 0.71, 0.68], roughness=1.0,
                 emissive=[1.0, 0.85, 0.65], strength=40.0, double_sided=False),
    ]
    tris = write_gltf(folder, 'cornell-indirect', [white, red, green, light], materials)
    cam = {'position': [0.0, 1.2, 3.9], 'target': [0.0, 1.35, 0.0], 'up': [0, 1, 0],
           'verticalFovDegrees': 40}
    write_description(os.path.join(out, 'cornell-indirect.scene.json'), {
        'gltf': 'cornell-indirect/cornell-indirect.gltf',
        'description': 'Cornell box (generated) whose only light faces the ceiling, 18 cm under '
                       'it: the scene is lit by the bright ceiling patch, so next-event '
                       'estimation finds no direct light below the light quad.',
        'camera': cam,
        'cameraPath': [
            {'time': 0.0, 'position': cam['position'], 'target': cam['target']},
            {'time': 1.0, 'position': [0.1, 1.25, 3.75], 'target': [0.0, 1.35, 0.0]},
            {'time': 2.0, 'position': [0.2, 1.3, 3.6], 'target': [0.05, 1.35, 0.0]},
        ],
    })
    return tris


def glossy_floor(out):
    """A 6 x 6 x 3 m room closed but for a 1.2 x 1.0 m opening in the roof. The sun, low in
    the +X sky, shines through the opening onto the lower part of the -X wall; the floor is
    glossy (roughness 0.25) and normal-mapped with bevelled tiles, and the camera looks across
    it towards that wall, so the floor shows a blurred reflection of the bright patch."""
    folder = os.path.join(out, 'glossy-floor')
    s, h, e = 3.0, 3.0, 0.02
    walls, floor = Mesh('walls', 0), Mesh('floor', 1, uv_scale=2.0, tangents=True)
    floor.rect(1, 0.0, [-s - e, -s - e], [s + e, s + e], +1)
    for axis, value, facing in ((0, -s, +1), (0, s, -1), (2, -s, +1), (2, s, -1)):
        walls.rect(axis, value, [-s - e, -e] if axis == 2 else [-e, -s - e],
                   [s + e, h + e] if axis == 2 else [h + e, s + e], facing)
    # Ceiling around the opening x in [ox0, ox1], z in [oz0, oz1].
    ox0, ox1, oz0, oz1 = -1.9, -0.7, -0.5, 0.5
    walls.rect(1, h, [-s - e, -s - e], [ox0, s + e], -1)
    walls.rect(1, h, [ox1, -s - e], [s + e, s + e], -1)
    walls.rect(1, h, [ox0, -s - e], [ox1, oz0], -1)
    walls.rect(1, h, [ox0, oz1], [ox1, s + e], -1)
    materials = [
        material('walls', WHITE, roughness=1.0),
        material('glossy-floor', [0.35, 0.35, 0.37], roughness=0.25, metallic=0.0,
                 normal_texture=0, normal_scale=1.0),
    ]
    images = [('floor-normal.png', floor_normal_map())]
    tris = write_gltf(folder, 'glossy-floor', [walls, floor], materials, images)
    sun_dir = normalize([1.0, 0.9, 0.08])
    cam = {'position': [2.6, 1.25, 0.9], 'target': [-1.2, -0.3, -0.1], 'up': [0, 1, 0],
           'verticalFovDegrees': 55}
    write_description(os.path.join(out, 'glossy-floor.scene.json'), {
        'gltf': 'glossy-floor/glossy-floor.gltf',
        'description': 'Glossy floor (generated): a closed room whose sun enters only through '
                       'a roof opening and lights a patch of one wall; the camera looks across '
                       'a glossy (roughness 0.25), normal-mapped tiled floor at its blurred '
                       'reflection of that patch.',
        'sun': {'direction': [r6(c) for c in sun_dir], 'radiance': [520000, 490000, 440000],
                'angularDiameterDegrees': 0.53},
        'camera': cam,
        'cameraPath': [
            {'time': 0.0, 'position': cam['position'], 'target': cam['target']},
            {'time': 1.0, 'position': [2.45, 1.25, 0.6], 'target': [-1.2, -0.3, -0.15]},
            {'time': 2.0, 'position': [2.3, 1.3, 0.3], 'target': [-1.2, -0.3, -0.2]},
        ],
    })
    return tris


def glossy_floor_with_sun(out, name, direction, description):
    """glossy-floor.scene.json with another sun (the same glTF, camera and path), written as
    NAME.scene.json: the light-change bench trains under glossy-floor, then switches to it."""
    with open(os.path.join(out, 'glossy-floor.scene.json')) as f:
        doc = json.load(f)
    doc['description'] = description
    doc['sun']['direction'] = [r6(c) for c in normalize(direction)]
    write_description(os.path.join(out, name + '.scene.json'), doc)
    return 0


def glossy_floor_sun_moved(out):
    """The sun turned 21 degrees toward +Z: its patch lands about a metre further along the
    wall and the floor reflects it elsewhere, while reprojection by depth and normals keeps
    every pixel's stale guide."""
    return glossy_floor_with_sun(
        out, 'glossy-floor-sun-moved', [1.0, 0.9, 0.6],
        'Glossy floor with the sun moved (generated): glossy-floor.scene.json with the sun 21 '
        'degrees further round, so its patch and the reflection of it move while the geometry '
        'stays (the light-change case of bench-quality).')


def glossy_floor_sun_swung(out):
    """The sun swung 38 degrees toward +Z: its patch lands about two metres along the wall, at
    the edge of the view, so most pixels' stale guides point at a wall that is now dark (the
    light-change bench's hard case)."""
    return glossy_floor_with_sun(
        out, 'glossy-floor-sun-swung', [1.0, 0.9, 1.2],
        'Glossy floor with the sun swung (generated): glossy-floor.scene.json with the sun 38 '
        'degrees further round, so its patch moves two metres along the wall and the old patch '
        'goes dark while the geometry stays (the hard light-change case of bench-quality).')


# --- the sliver stress scene -----------------------------------------------------------------


class SliverMesh:
    """Triangles of one material with shared vertices: vertices at the same (rounded) position
    are one vertex, so neighbouring slivers meet exactly along their edges (no cracks and no
    T-junctions, which a watertight ray-triangle test needs to be tested against)."""

    def __init__(self, name, material):
        self.name = name
        self.material = material
        self.tangents = False
        self.positions, self.normals, self.uvs, self.indices = [], [], [], []
        self._index = {}

    def vertex(self, p, normal, uv):
        key = tuple(r6(x) for x in p) + tuple(r6(x) for x in normal)
        if key not in self._index:
            self._index[key] = len(self.positions)
            self.positions.append(list(key[:3]))
            self.normals.append(list(key[3:]))
            self.uvs.append([r6(uv[0]), r6(uv[1])])
        return self._index[key]

    def triangle(self, a, b, c):
        pa, pb, pc = self.positions[a], self.positions[b], self.positions[c]
        if a in (b, c) or b == c or dot(cross(sub(pb, pa), sub(pc, pa)),
                                        cross(sub(pb, pa), sub(pc, pa))) == 0.0:
            return  # rounding collapsed it: a degenerate triangle adds nothing
        self.indices += [a, b, c]

    def triangle_count(self):
        return len(self.indices) // 3


def clip_convex(poly, axis, value, keep_below):
    """Sutherland-Hodgman: the part of a convex 2D polygon with p[axis] <= value (or >=)."""
    def inside(p):
        return p[axis] <= value if keep_below else p[axis] >= value
    out = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        if inside(p):
            out.append(p)
        if inside(p) != inside(q):
            t = (value - p[axis]) / (q[axis] - p[axis])
            out.append([p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])])
    return out


def sliver_rect(mesh, origin, eu, ev, size, angle, width, length):
    """The rectangle origin + u eu + v ev (u, v in [0, size]) cut into a lattice of
    length x width cells turned by `angle` (radians) from eu, each cell split along its long
    diagonal into two slivers of aspect ratio about length / width. Cells on the border are
    clipped to the rectangle. Front face: eu x ev."""
    normal = normalize(cross(eu, ev))
    d = [math.cos(angle), math.sin(angle)]   # along the slivers
    n = [-math.sin(angle), math.cos(angle)]  # across them
    W, H = size
    # Lattice range: the rectangle's corners in the (d, n) frame.
    corners = [[0.0, 0.0], [W, 0.0], [W, H], [0.0, H]]
    sd = [c[0] * d[0] + c[1] * d[1] for c in corners]
    sn = [c[0] * n[0] + c[1] * n[1] for c in corners]
    i0, i1 = int(math.floor(min(sd) / length)), int(math.ceil(max(sd) / length))
    j0, j1 = int(math.floor(min(sn) / width)), int(math.ceil(max(sn) / width))

    def lattice(i, j):
        return [i * length * d[0] + j * width * n[0], i * length * d[1] + j * width * n[1]]

    def vertex(uv):
        p = add(origin, add(mul(eu, uv[0]), mul(ev, uv[1])))
        return mesh.vertex(p, normal, uv)

    for j in range(j0, j1):
        for i in range(i0, i1):
            cell = [lattice(i, j), lattice(i + 1, j), lattice(i + 1, j + 1), lattice(i, j + 1)]
            if all(0.0 <= p[0] <= W and 0.0 <= p[1] <= H for p in cell):
                a, b, c, e = [vertex(p) for p in cell]
                mesh.triangle(a, b, c)
                mesh.triangle(a, c, e)
                continue
            poly = cell
            for axis, value, below in ((0, 0.0, False), (0, W, True), (1, 0.0, False),
                                       (1, H, True)):
                if poly:
                    poly = clip_convex(poly, axis, value, below)
            if len(poly) < 3:
                continue
            ids = [vertex(p) for p in poly]
            for k in range(1, len(ids) - 1):
                mesh.triangle(ids[0], ids[k], ids[k + 1])


def twisted_column(mesh, base, radius, height, segments, rings, twist):
    """A cylinder (no caps) whose quads are sheared round the axis by `twist` segments per
    ring: each triangle climbs a whole ring while turning, long, thin and diagonal."""
    def ring_vertex(k, r):
        a = 2.0 * math.pi * (k + r * twist) / segments
        c, s = math.cos(a), math.sin(a)
        p = [base[0] + radius * c, base[1] + height * r / rings, base[2] + radius * s]
        return mesh.vertex(p, [c, 0.0, s], [k / segments, r / rings])

    for r in range(rings):
        for k in range(segments):
            a, b = ring_vertex(k, r), ring_vertex((k + 1) % segments, r)
            c, e = ring_vertex((k + 1) % segments, r + 1), ring_vertex(k, r + 1)
            # Counter-clockwise seen from outside (+radial).
            mesh.triangle(a, e, c)
            mesh.triangle(a, c, b)


def sliver_sphere(mesh, centre, radius, segments, bands):
    """A UV sphere of many meridians and few bands: every triangle is a thin lune piece, and
    `segments` of them meet at each pole."""
    def vertex(k, b):
        theta = math.pi * b / bands
        phi = 2.0 * math.pi * k / segments
        nrm = [math.sin(theta) * math.cos(phi), math.cos(theta), math.sin(theta) * math.sin(phi)]
        return mesh.vertex(add(centre, mul(nrm, radius)), nrm, [k / segments, b / bands])

    for b in range(bands):
        for k in range(segments):
            a, c = vertex(k, b), vertex(k + 1, b)
            e, f = vertex(k + 1, b + 1), vertex(k, b + 1)
            mesh.triangle(a, c, e)
            mesh.triangle(a, e, f)


def sliver_disk(mesh, centre, normal, radius, segments):
    """A triangle fan of `segments` slivers round the centre, in the plane of `normal`."""
    normal = normalize(normal)
    t = normalize(cross(normal, [0.3, 1.0, 0.2]))
    b = cross(normal, t)
    mid = mesh.vertex(centre, normal, [0.5, 0.5])
    rim = []
    for k in range(segments):
        a = 2.0 * math.pi * k / segments
        p = add(centre, add(mul(t, radius * math.cos(a)), mul(b, radius * math.sin(a))))
        rim.append(mesh.vertex(p, normal, [0.5 + 0.5 * math.cos(a), 0.5 + 0.5 * math.sin(a)]))
    for k in range(segments):
        # t x b = normal, so increasing angle is counter-clockwise seen from the front.
        mesh.triangle(mid, rim[k], rim[(k + 1) % segments])


def sliver_room(out):
    """An 8 x 3 x 6 m closed room. Floor, ceiling and walls are cut into 1.5 m x 5 mm slivers
    (aspect ratio 300) at a different angle on each surface, none along an axis; in the room
    stand two twisted columns, a sphere of 1000 meridians and two tilted fans of 1500 slivers.
    A small emissive panel under the ceiling lights it. Every triangle's bounding box is much
    larger than the triangle, and they overlap heavily: plain object-split SAH cannot separate
    them, spatial splits can."""
    folder = os.path.join(out, 'sliver-room')
    sx, h, sz = 4.0, 3.0, 3.0
    width, length = 0.005, 1.5
    walls = SliverMesh('walls', 0)
    deg = math.radians
    # (origin, eu, ev, size, angle); eu x ev faces into the room.
    surfaces = (
        ([-sx, 0.0, sz], [1, 0, 0], [0, 0, -1], (2 * sx, 2 * sz), deg(35)),   # floor, +y
        ([-sx, h, -sz], [1, 0, 0], [0, 0, 1], (2 * sx, 2 * sz), deg(55)),     # ceiling, -y
        ([-sx, 0.0, -sz], [1, 0, 0], [0, 1, 0], (2 * sx, h), deg(30)),        # back, +z
        ([sx, 0.0, sz], [-1, 0, 0], [0, 1, 0], (2 * sx, h), deg(50)),         # front, -z
        ([-sx, 0.0, sz], [0, 0, -1], [0, 1, 0], (2 * sz, h), deg(40)),        # left, +x
        ([sx, 0.0, -sz], [0, 0, 1], [0, 1, 0], (2 * sz, h), deg(60)),         # right, -x
    )
    for origin, eu, ev, size, angle in surfaces:
        sliver_rect(walls, [float(c) for c in origin], [float(c) for c in eu],
                    [float(c) for c in ev], size, angle, width, length)
    objects = SliverMesh('objects', 1)
    twisted_column(objects, [-2.2, 0.0, -1.6], 0.3, h, 400, 4, 40)
    twisted_column(objects, [2.0, 0.0, -1.8], 0.25, h, 400, 4, -40)
    sliver_sphere(objects, [0.3, 0.7, -0.6], 0.7, 1000, 4)
    shiny = SliverMesh('fans', 2)
    sliver_disk(shiny, [-1.2, 1.2, 0.6], [0.5, 0.6, 0.62], 0.6, 1500)
    sliver_disk(shiny, [1.6, 0.9, 0.4], [-0.7, 0.5, 0.5], 0.5, 1500)
    light = Mesh('light', 3)
    light.rect(1, h - 0.02, [-0.6, -0.5], [0.6, 0.5], -1)
    materials = [
        material('walls', WHITE, roughness=1.0),
        material('objects', [0.6, 0.45, 0.3], roughness=0.8),
        material('fans', [0.3, 0.45, 0.65], roughness=0.4),
        material('light', [0.0, 0.0, 0.0], roughness=1.0, emissive=[1.0, 0.92, 0.8],
                 strength=60.0, double_sided=False),
    ]
    tris = write_gltf(folder, 'sliver-room', [walls, objects, shiny, light], materials)
    cam = {'position': [3.3, 1.7, 2.5], 'target': [-1.0, 1.0, -1.2], 'up': [0, 1, 0],
           'verticalFovDegrees': 60}
    write_description(os.path.join(out, 'sliver-room.scene.json'), {
        'gltf': 'sliver-room/sliver-room.gltf',
        'description': 'Sliver room (generated): a BVH stress scene whose every surface is cut '
                       'into long thin triangles (aspect ratio 100-1000) diagonal to the axes, '
                       'so that their bounding boxes overlap heavily. Lit by a small panel '
                       'under the ceiling.',
        'camera': cam,
    })
    return tris


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=HERE, help='folder to write into (default: this one)')
    args = parser.parse_args()
    for name, make in (('ajar-door', ajar_door), ('cornell-indirect', cornell_indirect),
                       ('glossy-floor', glossy_floor),
                       ('glossy-floor-sun-moved', glossy_floor_sun_moved),
                       ('glossy-floor-sun-swung', glossy_floor_sun_swung),
                       ('sliver-room', sliver_room)):
        print('%s: %d triangles' % (name, make(args.out)))


if __name__ == '__main__':
    main()
