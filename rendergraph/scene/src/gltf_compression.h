// glTF mesh compression: EXT_meshopt_compression (buffer views) and KHR_draco_mesh_compression
// (primitives). Both are decoded into ordinary uncompressed buffer views after tinygltf has
// parsed the file, so the importer reads compressed and plain files the same way. Not installed.
#pragma once

#include <tiny_gltf.h>

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace guidegraph::detail {

// Rewrites what tinygltf would refuse in files written as these extensions allow, or returns
// nothing when the file needs no change:
//   - a data-less EXT_meshopt_compression fallback buffer ("extensions":
//     {"EXT_meshopt_compression": {"fallback": true}}, no uri: tinygltf says "Invalid
//     byteLength") becomes a one-byte placeholder; nothing reads it, every view into it is
//     decoded from its compressed source;
//   - a KHR_draco_mesh_compression primitive's index accessor without a buffer view (tinygltf:
//     "invalid bufferView") points at the Draco view until the decoded indices replace it.
std::optional<nlohmann::json> prepareForTinygltf(const nlohmann::json& doc);

// Replaces every bufferView carrying EXT_meshopt_compression by a view of a new buffer that
// holds the decoded bytes. `label` prefixes error messages (the file name).
void decodeMeshoptBufferViews(tinygltf::Model& model, const std::string& label);

// Replaces the accessors of every primitive carrying KHR_draco_mesh_compression (indices and
// the attributes the extension names) by accessors of new buffers with the decoded values,
// in the component types the accessors declare.
void decodeDracoPrimitives(tinygltf::Model& model, const std::string& label);

}  // namespace guidegraph::detail
