// Shader "constant": every surface voxel gets the same RGBA, or only some channels are replaced.
//
//   {"type": "constant", "rgba": [r, g, b, a]}    replaces all four channels
//   {"type": "constant", "rgb": [r, g, b]}        replaces the colour, keeps the mesh's A
//   {"type": "constant", "alpha": a}              replaces A, keeps the mesh's colour
#include <metamer/io/ShaderParams.h>
#include <metamer/io/SurfaceShader.h>

namespace metamer {
namespace {

class ConstantShader final : public SurfaceShader {
public:
    ConstantShader(const nlohmann::json& params, const std::string& where) {
        ShaderParams p(params, where, {"rgba", "rgb", "alpha"});
        if (p.has("rgba")) {
            const glm::vec4 v = p.rgba("rgba");
            mRgb = glm::vec3(v);
            mAlpha = v.a;
            mSetRgb = mSetAlpha = true;
        }
        if (p.has("rgb")) {
            mRgb = p.rgb("rgb");
            mSetRgb = true;
        }
        if (p.has("alpha")) {
            mAlpha = p.unitNumber("alpha");
            mSetAlpha = true;
        }
        if (!mSetRgb && !mSetAlpha)
            throw InputError(where + ": shader 'constant' needs 'rgba', 'rgb' or 'alpha'");
    }

    void shade(ShadeSample* samples, size_t n) const override {
        for (size_t i = 0; i < n; ++i) {
            if (mSetRgb) samples[i].rgba = glm::vec4(mRgb, samples[i].rgba.a);
            if (mSetAlpha) samples[i].rgba.a = mAlpha;
        }
    }

private:
    glm::vec3 mRgb{1.0f};
    float mAlpha = 1.0f;
    bool mSetRgb = false, mSetAlpha = false;
};

const Registrar<SurfaceShaderRegistry> sRegister("constant", [](const nlohmann::json& params,
                                                                const std::string& where) {
    return std::make_unique<ConstantShader>(params, where);
});

} // namespace
} // namespace metamer
