// Shader "plane-cut": a piecewise-constant override on one side of a plane (the paper's Fig. 10,
// "α = 0 and RGB = 1 where x < 0.5", to reveal what lies inside a skin). Positions are normalised
// print coordinates: 0..1 over the print's bounding box on each axis.
//
//   {"type": "plane-cut", "axis": "x", "position": 0.5, "side": "below",
//    "rgb": [1, 1, 1], "alpha": 0}
//
//   axis      "x", "y" or "z" (default "x"): the plane is  coordinate = position
//   position  number in [0, 1] (default 0.5)
//   normal    [nx, ny, nz], finite, not all 0: a general plane  n·p = offset  instead of
//             axis/position (giving both forms is an error); n need not be unit length
//   offset    finite number, required with normal (and only with it)
//   side      "below" (default): voxels with  coordinate < position  (n·p < offset);
//             "above": voxels with  coordinate ≥ position  (n·p ≥ offset), so the two sides
//             partition the print and no voxel lies on neither
//   rgb       [r, g, b] in [0, 1]: colour given to the voxels on that side
//   alpha     number in [0, 1]: A given to the voxels on that side
// At least one of rgb and alpha is required. Voxels on the other side keep the mesh's RGBA.
#include <metamer/io/ShaderParams.h>
#include <metamer/io/SurfaceShader.h>

#include <glm/geometric.hpp>

#include <cmath>

namespace metamer {
namespace {

class PlaneCutShader final : public SurfaceShader {
public:
    PlaneCutShader(const nlohmann::json& params, const std::string& where) {
        ShaderParams p(params, where,
                       {"axis", "position", "normal", "offset", "side", "rgb", "alpha"});
        const bool axisForm = p.has("axis") || p.has("position");
        const bool planeForm = p.has("normal") || p.has("offset");
        if (axisForm && planeForm)
            throw InputError(where + ": give either 'axis'/'position' or 'normal'/'offset', "
                                     "not both");
        if (planeForm) {
            if (!p.has("normal") || !p.has("offset"))
                throw InputError(where + ": 'normal' and 'offset' go together (the plane "
                                         "n·p = offset); one of them is missing");
            mNormal = readNormal(params.at("normal"), where + ".normal");
            mOffset = p.number("offset");
        } else {
            mNormal = glm::dvec3(0.0);
            mNormal[p.axis("axis", /*fallback=*/0)] = 1.0;
            mOffset = p.number("position", /*fallback=*/0.5);
            if (mOffset < 0.0 || mOffset > 1.0)
                throw InputError(where + ".position: expected a number in [0, 1], got " +
                                 std::to_string(mOffset));
        }
        const std::string side = p.string("side", "below");
        if (side != "below" && side != "above")
            throw InputError(where + ".side: expected \"below\" or \"above\", got \"" + side +
                             "\"" + didYouMean(side, {"below", "above"}));
        mBelow = side == "below";
        if (p.has("rgb")) {
            mRgb = p.rgb("rgb");
            mSetRgb = true;
        }
        if (p.has("alpha")) {
            mAlpha = p.unitNumber("alpha");
            mSetAlpha = true;
        }
        if (!mSetRgb && !mSetAlpha)
            throw InputError(where + ": shader 'plane-cut' needs 'rgb' or 'alpha' (or both)");
    }

    void shade(ShadeSample* samples, size_t n) const override {
        for (size_t i = 0; i < n; ++i) {
            ShadeSample& s = samples[i];
            const bool below = glm::dot(mNormal, s.printCoord) < mOffset;
            if (below != mBelow) continue;
            if (mSetRgb) s.rgba = glm::vec4(mRgb, s.rgba.a);
            if (mSetAlpha) s.rgba.a = mAlpha;
        }
    }

private:
    static glm::dvec3 readNormal(const nlohmann::json& v, const std::string& where) {
        const char* expected = ": expected an array of 3 finite numbers, not all 0";
        if (!v.is_array() || v.size() != 3) throw InputError(where + expected);
        glm::dvec3 n;
        for (int i = 0; i < 3; ++i) {
            if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
                throw InputError(where + expected);
            n[i] = v[i].get<double>();
        }
        if (n == glm::dvec3(0.0)) throw InputError(where + expected);
        return n;
    }

    glm::dvec3 mNormal{1.0, 0.0, 0.0};
    double mOffset = 0.5;
    bool mBelow = true;
    glm::vec3 mRgb{1.0f};
    float mAlpha = 1.0f;
    bool mSetRgb = false, mSetAlpha = false;
};

const Registrar<SurfaceShaderRegistry> sRegister("plane-cut", [](const nlohmann::json& params,
                                                                 const std::string& where) {
    return std::make_unique<PlaneCutShader>(params, where);
});

} // namespace
} // namespace metamer
