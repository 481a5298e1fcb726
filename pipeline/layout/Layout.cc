// metamer layout: rigid groups (scenes or meshes) packed onto the build plate by shelves.
//
// Shelf packing ("first fit decreasing height" with the gap between footprints) is a simple,
// deterministic rule that keeps the rows straight, which is how trays of copies are usually
// laid out by hand; no Debian package offers rectangle packing as a C++ library, and the rule
// is a few lines.
#include <metamer/core/Error.h>
#include <metamer/layout/Layout.h>
#include <metamer/voxelize/SceneObjects.h>

#include <glm/common.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <numeric>

namespace metamer {

namespace fs = std::filesystem;

namespace {

std::string mm(double v) {
    return fmt::format("{:.4g}", v);
}

std::string inputName(const Scene& scene) {
    return scene.path.empty() ? scene.objects.front().mesh : scene.path;
}

/// The object as it goes into the tray: the input's fit (mm = k · u + c) and the placement
/// (+ p) folded into its transform, which keeps its own form (parts or matrix).
ObjectTransform placedTransform(const std::optional<ObjectTransform>& own, double k,
                                const glm::dvec3& c) {
    ObjectTransform t;
    if (own && own->matrix) {
        glm::dmat4 m = *own->matrix;
        for (int col = 0; col < 3; ++col)
            m[col] = glm::dvec4(glm::dvec3(m[col]) * k, 0.0);
        m[3] = glm::dvec4(glm::dvec3(m[3]) * k + c, 1.0);
        t.matrix = m;
        return t;
    }
    // k · (T · R · S · u) + c = (k·T + c) · R · (k·S) · u, since k is uniform.
    const glm::dvec3 t0 = own && own->translate ? *own->translate : glm::dvec3(0.0);
    t.translate = t0 * k + c;
    if (own && own->rotate) t.rotate = own->rotate;
    const glm::dvec3 s = (own && own->scale ? *own->scale : glm::dvec3(1.0)) * k;
    if (s != glm::dvec3(1.0)) t.scale = s;
    return t;
}

} // namespace

std::vector<std::optional<glm::dvec2>> packFootprints(const std::vector<glm::dvec2>& sizes,
                                                      double plateWidth, double plateDepth,
                                                      double gap) {
    std::vector<size_t> order(sizes.size());
    std::iota(order.begin(), order.end(), size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
        if (sizes[a].y != sizes[b].y) return sizes[a].y > sizes[b].y;
        return sizes[a].x > sizes[b].x;
    });
    struct Shelf {
        double y, depth, x; ///< x: where the row's last footprint ends
    };
    std::vector<Shelf> shelves;
    std::vector<std::optional<glm::dvec2>> at(sizes.size());
    for (const size_t i : order) {
        const glm::dvec2 s = sizes[i];
        if (s.x > plateWidth || s.y > plateDepth) continue;
        bool placed = false;
        for (auto& shelf : shelves) {
            const double x = shelf.x + gap; // a row is never empty
            if (x + s.x <= plateWidth) {
                at[i] = glm::dvec2(x, shelf.y);
                shelf.x = x + s.x;
                placed = true;
                break;
            }
        }
        if (placed) continue;
        const double y = shelves.empty() ? 0.0 : shelves.back().y + shelves.back().depth + gap;
        if (y + s.y <= plateDepth) {
            shelves.push_back({y, s.y, s.x});
            at[i] = glm::dvec2(0.0, y);
        }
    }
    return at;
}

LayoutResult layoutScenes(const std::vector<Scene>& inputs, const LayoutSettings& settings) {
    if (inputs.empty()) throw UsageError("give at least one scene or mesh");
    if (!(settings.plateWidth > 0 && settings.plateDepth > 0 &&
          std::isfinite(settings.plateWidth) && std::isfinite(settings.plateDepth)) ||
        (settings.plateHeight &&
         !(*settings.plateHeight > 0 && std::isfinite(*settings.plateHeight))))
        throw UsageError("the plate's sides must be positive numbers of mm");
    if (!(settings.gap >= 0 && std::isfinite(settings.gap)))
        throw UsageError("the gap must be 0 or more mm");
    if (settings.copies < 1) throw UsageError("the number of copies must be at least 1");

    // Each input as it would print alone, and its bounding box in mm.
    struct Group {
        LoadedScene loaded;
        glm::dvec3 lo{1e300}, hi{-1e300};
    };
    std::vector<Group> groups(inputs.size());
    LayoutResult result;
    std::optional<glm::dvec3> voxel;
    std::string voxelFrom;
    SceneOverrides overrides;
    overrides.read = settings.read;
    for (size_t i = 0; i < inputs.size(); ++i) {
        const Scene& scene = inputs[i];
        if (scene.voxel) {
            if (voxel && *voxel != *scene.voxel)
                throw InputError(inputName(scene) + " and " + voxelFrom +
                                 " give different voxel sizes; one tray is printed with one "
                                 "(give them the same \"voxel\", or leave it out)");
            voxel = scene.voxel;
            voxelFrom = inputName(scene);
        }
        Group& g = groups[i];
        g.loaded = loadScene(scene, overrides);
        if (!scene.path.empty()) result.inputs.push_back(scene.path);
        for (const auto& in : g.loaded.inputs)
            result.inputs.push_back(in);
        for (const auto& o : g.loaded.objects)
            for (const auto& v : o.mesh.positions) {
                g.lo = glm::min(g.lo, v);
                g.hi = glm::max(g.hi, v);
            }
        g.loaded.objects = {}; // only the box, scale and offset are needed from here on
        const glm::dvec3 e = g.hi - g.lo;
        if (e.x > settings.plateWidth || e.y > settings.plateDepth)
            throw InputError(inputName(scene) + ": its footprint, " + mm(e.x) + " × " + mm(e.y) +
                             " mm, is larger than the " + mm(settings.plateWidth) + " × " +
                             mm(settings.plateDepth) + " mm plate");
        if (settings.plateHeight && e.z > *settings.plateHeight)
            throw InputError(inputName(scene) + ": it is " + mm(e.z) +
                             " mm tall, more than the plate's " + mm(*settings.plateHeight) +
                             " mm");
    }

    std::vector<glm::dvec2> sizes;
    for (size_t i = 0; i < inputs.size(); ++i)
        for (int c = 1; c <= settings.copies; ++c) {
            LayoutItem item;
            item.input = i;
            item.copy = c;
            result.items.push_back(item);
            sizes.push_back(glm::dvec2(groups[i].hi - groups[i].lo));
        }
    const auto at = packFootprints(sizes, settings.plateWidth, settings.plateDepth, settings.gap);
    const size_t fit =
        size_t(std::count_if(at.begin(), at.end(), [](const auto& a) { return bool(a); }));
    if (fit < at.size())
        throw InputError("only " + std::to_string(fit) + " of the " + std::to_string(at.size()) +
                         " parts fit on the " + mm(settings.plateWidth) + " × " +
                         mm(settings.plateDepth) + " mm plate with a " + mm(settings.gap) +
                         " mm gap" +
                         (inputs.size() == 1
                              ? " (" + std::to_string(fit) + " copies or a larger plate would fit)"
                              : ""));

    result.tray.voxel = voxel;
    for (size_t n = 0; n < result.items.size(); ++n) {
        LayoutItem& item = result.items[n];
        const Group& g = groups[item.input];
        const Scene& scene = inputs[item.input];
        const glm::dvec3 corner(at[n]->x, at[n]->y, 0.0);
        item.lo = corner;
        item.hi = corner + (g.hi - g.lo);
        result.used = glm::max(result.used, glm::dvec2(item.hi));
        // mm in the tray = k · u + offset − lo + corner.
        const glm::dvec3 c = g.loaded.offset - g.lo + corner;
        for (const SceneObject& so : scene.objects) {
            SceneObject o = so;
            if (settings.copies > 1) {
                const std::string base =
                    so.name.empty() ? fs::path(so.mesh).stem().string() : so.name;
                o.name = base + "#" + std::to_string(item.copy);
            }
            o.transform = placedTransform(so.transform, g.loaded.scale, c);
            // Shaders keep normalising over their own copy (its bounding box), not the tray.
            if (so.shader)
                o.shaderBox =
                    so.shaderBox
                        ? std::array<glm::dvec3, 2>{(*so.shaderBox)[0] * g.loaded.scale + c,
                                                    (*so.shaderBox)[1] * g.loaded.scale + c}
                        : std::array<glm::dvec3, 2>{corner, corner + (g.hi - g.lo)};
            result.tray.objects.push_back(std::move(o));
        }
    }
    return result;
}

} // namespace metamer
