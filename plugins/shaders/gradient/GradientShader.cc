// Shader "gradient": a linear ramp of A (and optionally RGB) along one axis of the print (the
// paper's Fig. 9, where the back of a head fades to clear to reveal the brain). Positions are
// normalised print coordinates: 0..1 over the print's bounding box on each axis.
//
//   {"type": "gradient", "axis": "z", "from": 0, "to": 1, "alpha_from": 1, "alpha_to": 0}
//
//   axis        "x", "y" or "z" (default "z")
//   from, to    numbers in [0, 1] (defaults 0 and 1): where the ramp starts and ends on the axis;
//               from > to runs the ramp the other way; from = to gives a step at that position
//   alpha_from  A at and before 'from', number in [0, 1] (default 1)
//   alpha_to    A at and beyond 'to', number in [0, 1] (default 0)
//   rgb_from    [r, g, b] in [0, 1] at 'from'; optional, but given together with rgb_to
//   rgb_to      [r, g, b] in [0, 1] at 'to'
// With t = clamp((c − from) / (to − from), 0, 1) for the voxel's coordinate c, A becomes
// mix(alpha_from, alpha_to, t) and, when given, RGB becomes mix(rgb_from, rgb_to, t); without
// rgb_from/rgb_to the mesh's colour is kept (the paper: "the skin color is not altered").
#include <metamer/io/ShaderParams.h>
#include <metamer/io/SurfaceShader.h>

#include <algorithm>

namespace metamer {
namespace {

class GradientShader final : public SurfaceShader {
public:
    GradientShader(const nlohmann::json& params, const std::string& where) {
        ShaderParams p(params, where,
                       {"axis", "from", "to", "alpha_from", "alpha_to", "rgb_from", "rgb_to"});
        mAxis = p.axis("axis", /*fallback=*/2);
        mFrom = p.unitNumber("from", /*fallback=*/0.0f);
        mTo = p.unitNumber("to", /*fallback=*/1.0f);
        mAlphaFrom = p.unitNumber("alpha_from", /*fallback=*/1.0f);
        mAlphaTo = p.unitNumber("alpha_to", /*fallback=*/0.0f);
        if (p.has("rgb_from") != p.has("rgb_to"))
            throw InputError(where + ": 'rgb_from' and 'rgb_to' go together; " +
                             (p.has("rgb_from") ? "'rgb_to'" : "'rgb_from'") + " is missing");
        if (p.has("rgb_from")) {
            mRgbFrom = p.rgb("rgb_from");
            mRgbTo = p.rgb("rgb_to");
            mSetRgb = true;
        }
    }

    void shade(ShadeSample* samples, size_t n) const override {
        for (size_t i = 0; i < n; ++i) {
            ShadeSample& s = samples[i];
            const float t = rampPosition(s.printCoord[mAxis]);
            s.rgba.a = mAlphaFrom + (mAlphaTo - mAlphaFrom) * t;
            if (mSetRgb) {
                const glm::vec3 rgb = mRgbFrom + (mRgbTo - mRgbFrom) * t;
                s.rgba = glm::vec4(rgb, s.rgba.a);
            }
        }
    }

private:
    /// 0 at 'from', 1 at 'to', clamped outside.
    float rampPosition(double c) const {
        if (mFrom == mTo) return c < double(mFrom) ? 0.0f : 1.0f;
        const double t = (c - double(mFrom)) / (double(mTo) - double(mFrom));
        return float(std::clamp(t, 0.0, 1.0));
    }

    int mAxis = 2;
    float mFrom = 0.0f, mTo = 1.0f;
    float mAlphaFrom = 1.0f, mAlphaTo = 0.0f;
    glm::vec3 mRgbFrom{1.0f}, mRgbTo{1.0f};
    bool mSetRgb = false;
};

const Registrar<SurfaceShaderRegistry> sRegister("gradient", [](const nlohmann::json& params,
                                                                const std::string& where) {
    return std::make_unique<GradientShader>(params, where);
});

} // namespace
} // namespace metamer
