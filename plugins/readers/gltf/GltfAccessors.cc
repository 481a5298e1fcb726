#include "GltfAccessors.h"

#include <metamer/core/Error.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace metamer {
namespace gltf {

namespace {

// Accessors without a bufferView are all zeros (glTF 2.0, accessors) and cost memory without
// costing file size: refuse absurd counts before allocating them.
constexpr size_t kMaxZeroAccessorCount = size_t(1) << 26;

int componentSize(int componentType) {
    switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return 4;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
        return 8;
    default:
        return 0;
    }
}

int componentCount(int type) {
    switch (type) {
    case TINYGLTF_TYPE_SCALAR:
        return 1;
    case TINYGLTF_TYPE_VEC2:
        return 2;
    case TINYGLTF_TYPE_VEC3:
        return 3;
    case TINYGLTF_TYPE_VEC4:
        return 4;
    default:
        return 0; // matrices are never vertex attributes or indices
    }
}

template <typename T> T load(const unsigned char* p) {
    T v; // glTF is little-endian, as are the hosts Metamer runs on
    std::memcpy(&v, p, sizeof(T));
    return v;
}

// One component as a number; normalised integers as glTF 2.0 defines them (signed: max(c/M, -1)).
double decodeComponent(const unsigned char* p, int componentType, bool normalized) {
    switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
        const double v = load<int8_t>(p);
        return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
        const double v = load<uint8_t>(p);
        return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
        const double v = load<int16_t>(p);
        return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        const double v = load<uint16_t>(p);
        return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_INT: {
        const double v = load<int32_t>(p);
        return normalized ? std::max(v / 2147483647.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
        const double v = load<uint32_t>(p);
        return normalized ? v / 4294967295.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return load<float>(p);
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
        return load<double>(p);
    default:
        return 0.0;
    }
}

bool isInteger(int componentType) {
    return componentType != TINYGLTF_COMPONENT_TYPE_FLOAT &&
           componentType != TINYGLTF_COMPONENT_TYPE_DOUBLE;
}

// Throws unless count elements of elementSize bytes, stride apart, starting at offset fit into
// length bytes. Written without products that could overflow.
void checkElementRange(size_t offset, size_t count, size_t stride, size_t elementSize,
                       size_t length, const std::string& where, const std::string& what,
                       const std::string& region) {
    if (count == 0) return;
    const bool fits = offset <= length && elementSize <= length - offset &&
                      (count - 1) <= (length - offset - elementSize) / stride;
    if (!fits)
        throw InputError(where + what + ": " + std::to_string(count) + " elements of " +
                         std::to_string(elementSize) + " bytes (stride " + std::to_string(stride) +
                         ") from byte " + std::to_string(offset) + " do not fit into " + region +
                         " of " + std::to_string(length) + " bytes");
}

} // namespace

std::string accessorTypeName(int type) {
    switch (type) {
    case TINYGLTF_TYPE_SCALAR:
        return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
        return "VEC2";
    case TINYGLTF_TYPE_VEC3:
        return "VEC3";
    case TINYGLTF_TYPE_VEC4:
        return "VEC4";
    case TINYGLTF_TYPE_MAT2:
        return "MAT2";
    case TINYGLTF_TYPE_MAT3:
        return "MAT3";
    case TINYGLTF_TYPE_MAT4:
        return "MAT4";
    default:
        return "unknown type " + std::to_string(type);
    }
}

std::string componentTypeName(int componentType) {
    switch (componentType) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
        return "byte";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return "unsigned byte";
    case TINYGLTF_COMPONENT_TYPE_SHORT:
        return "short";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return "unsigned short";
    case TINYGLTF_COMPONENT_TYPE_INT:
        return "int";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
        return "unsigned int";
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return "float";
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
        return "double";
    default:
        return "unknown component type " + std::to_string(componentType);
    }
}

const tinygltf::Accessor& accessorAt(const tinygltf::Model& model, int index,
                                     const std::string& where, const std::string& what) {
    if (index < 0 || size_t(index) >= model.accessors.size())
        throw InputError(where + what + " refers to accessor " + std::to_string(index) +
                         ", but the file has " + std::to_string(model.accessors.size()));
    return model.accessors[size_t(index)];
}

const unsigned char* bufferViewBytes(const tinygltf::Model& model, int index,
                                     const std::string& where, const std::string& what,
                                     size_t* length) {
    if (index < 0 || size_t(index) >= model.bufferViews.size())
        throw InputError(where + what + " refers to bufferView " + std::to_string(index) +
                         ", but the file has " + std::to_string(model.bufferViews.size()));
    const tinygltf::BufferView& view = model.bufferViews[size_t(index)];
    if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size())
        throw InputError(where + what + ": bufferView " + std::to_string(index) +
                         " refers to buffer " + std::to_string(view.buffer) +
                         ", but the file has " + std::to_string(model.buffers.size()));
    const std::vector<unsigned char>& data = model.buffers[size_t(view.buffer)].data;
    if (view.byteOffset > data.size() || view.byteLength > data.size() - view.byteOffset)
        throw InputError(where + what + ": bufferView " + std::to_string(index) + " spans bytes " +
                         std::to_string(view.byteOffset) + ".." +
                         std::to_string(view.byteOffset + view.byteLength) + " of buffer " +
                         std::to_string(view.buffer) + ", which has " +
                         std::to_string(data.size()) + " bytes");
    *length = view.byteLength;
    return data.data() + view.byteOffset;
}

AccessorValues readAccessor(const tinygltf::Model& model, int index, const std::string& where,
                            const std::string& what, Normalize normalize) {
    const tinygltf::Accessor& acc = accessorAt(model, index, where, what);
    const std::string name = what + " (accessor " + std::to_string(index) + ")";
    const int components = componentCount(acc.type);
    const int compSize = componentSize(acc.componentType);
    if (components == 0 || compSize == 0)
        throw InputError(where + name + " has type " + accessorTypeName(acc.type) + " of " +
                         componentTypeName(acc.componentType) +
                         ", which is not a vertex attribute or index type");
    const bool normalized =
        isInteger(acc.componentType) && (normalize == Normalize::Always || acc.normalized);
    const size_t elementSize = size_t(components) * size_t(compSize);

    AccessorValues out;
    out.count = acc.count;
    out.components = components;

    if (acc.bufferView >= 0) {
        size_t length = 0;
        const unsigned char* bytes = bufferViewBytes(model, acc.bufferView, where, name, &length);
        const size_t declaredStride = model.bufferViews[size_t(acc.bufferView)].byteStride;
        const size_t stride = declaredStride != 0 ? declaredStride : elementSize;
        checkElementRange(acc.byteOffset, acc.count, stride, elementSize, length, where, name,
                          "bufferView " + std::to_string(acc.bufferView));
        out.values.resize(acc.count * size_t(components));
        for (size_t i = 0; i < acc.count; ++i) {
            const unsigned char* element = bytes + acc.byteOffset + i * stride;
            for (int c = 0; c < components; ++c)
                out.values[i * size_t(components) + size_t(c)] = decodeComponent(
                    element + size_t(c) * size_t(compSize), acc.componentType, normalized);
        }
    } else {
        if (acc.count > kMaxZeroAccessorCount)
            throw InputError(where + name + " has no bufferView but claims " +
                             std::to_string(acc.count) + " elements");
        out.values.assign(acc.count * size_t(components), 0.0);
    }

    if (acc.sparse.isSparse) {
        const auto& sparse = acc.sparse;
        if (sparse.count < 0 || size_t(sparse.count) > acc.count)
            throw InputError(where + name + ": sparse count " + std::to_string(sparse.count) +
                             " exceeds the accessor's " + std::to_string(acc.count) + " elements");
        const int indexType = sparse.indices.componentType;
        if (indexType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE &&
            indexType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
            indexType != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT)
            throw InputError(where + name + ": sparse indices of type " +
                             componentTypeName(indexType) +
                             " (glTF allows unsigned byte, short or int)");
        if (sparse.indices.byteOffset < 0 || sparse.values.byteOffset < 0)
            throw InputError(where + name + ": negative sparse byteOffset");
        const size_t n = size_t(sparse.count);
        size_t indexLength = 0, valueLength = 0;
        const unsigned char* indexBytes = bufferViewBytes(model, sparse.indices.bufferView, where,
                                                          name + " sparse indices", &indexLength);
        const unsigned char* valueBytes = bufferViewBytes(model, sparse.values.bufferView, where,
                                                          name + " sparse values", &valueLength);
        const size_t indexSize = size_t(componentSize(indexType));
        checkElementRange(size_t(sparse.indices.byteOffset), n, indexSize, indexSize, indexLength,
                          where, name + " sparse indices",
                          "bufferView " + std::to_string(sparse.indices.bufferView));
        checkElementRange(size_t(sparse.values.byteOffset), n, elementSize, elementSize,
                          valueLength, where, name + " sparse values",
                          "bufferView " + std::to_string(sparse.values.bufferView));
        for (size_t k = 0; k < n; ++k) {
            const double target = decodeComponent(
                indexBytes + size_t(sparse.indices.byteOffset) + k * indexSize, indexType, false);
            if (target >= double(acc.count))
                throw InputError(where + name + ": sparse index " + std::to_string(size_t(target)) +
                                 " is past the accessor's " + std::to_string(acc.count) +
                                 " elements");
            const size_t i = size_t(target);
            const unsigned char* element =
                valueBytes + size_t(sparse.values.byteOffset) + k * elementSize;
            for (int c = 0; c < components; ++c)
                out.values[i * size_t(components) + size_t(c)] = decodeComponent(
                    element + size_t(c) * size_t(compSize), acc.componentType, normalized);
        }
    }
    return out;
}

} // namespace gltf
} // namespace metamer
