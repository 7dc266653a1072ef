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


def glossy_floor_sun_moved(out):
    """The glossy floor with the sun turned 21 degrees toward +Z (the same glTF): its
    patch lands about a metre further along the wall, the floor reflects it elsewhere, and the
    geometry is unchanged, so reprojection by depth and normals keeps every pixel's stale
    guide. The light-change bench switches to it after training on glossy-floor."""
    with open(os.path.join(out, 'glossy-floor.scene.json')) as f:
        doc = json.load(f)
    doc['description'] = ('Glossy floor with the sun moved (generated): glossy-floor.scene.json '
                          'with the sun 21 degrees further round, so its patch and the '
                          'reflection of it move while the geometry stays (the light-change '
                          'case of bench-quality).')
    doc['sun']['direction'] = [r6(c) for c in normalize([1.0, 0.9, 0.6])]
    write_description(os.path.join(out, 'glossy-floor-sun-moved.scene.json'), doc)
    return 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--out', default=HERE, help='folder to write into (default: this one)')
    args = parser.parse_args()
    for name, make in (('ajar-door', ajar_door), ('cornell-indirect', cornell_indirect),
                       ('glossy-floor', glossy_floor),
                       ('glossy-floor-sun-moved', glossy_floor_sun_moved)):
        print('%s: %d triangles' % (name, make(args.out)))


if __name__ == '__main__':
    main()
