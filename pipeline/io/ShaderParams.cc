#include <metamer/io/ShaderParams.h>

#include <cmath>

namespace metamer {

ShaderParams::ShaderParams(const nlohmann::json& params, std::string where,
                           std::vector<std::string> known)
    : mParams(params), mWhere(std::move(where)) {
    if (!mParams.is_object()) throw InputError(mWhere + ": expected an object");
    for (auto it = mParams.begin(); it != mParams.end(); ++it) {
        bool ok = false;
        for (const auto& k : known)
            ok = ok || k == it.key();
        if (!ok)
            throw InputError(mWhere + ": unknown key '" + it.key() + "'" +
                             didYouMean(it.key(), known));
    }
}

void ShaderParams::fail(const std::string& key, const std::string& what) const {
    throw InputError(mWhere + "." + key + ": expected " + what);
}

double ShaderParams::number(const std::string& key) const {
    if (!has(key)) fail(key, "a number (it is required)");
    const auto& v = mParams.at(key);
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail(key, "a finite number");
    return v.get<double>();
}

double ShaderParams::number(const std::string& key, double fallback) const {
    return has(key) ? number(key) : fallback;
}

float ShaderParams::unitNumber(const std::string& key) const {
    const double v = number(key);
    if (v < 0.0 || v > 1.0) fail(key, "a number in [0, 1], got " + std::to_string(v));
    return float(v);
}

float ShaderParams::unitNumber(const std::string& key, float fallback) const {
    return has(key) ? unitNumber(key) : fallback;
}

glm::vec3 ShaderParams::rgb(const std::string& key) const {
    const auto& v = mParams.at(key);
    if (!v.is_array() || v.size() != 3) fail(key, "an array of 3 numbers in [0, 1]");
    glm::vec3 out;
    for (int i = 0; i < 3; ++i) {
        if (!v[i].is_number() || !(v[i].get<double>() >= 0.0 && v[i].get<double>() <= 1.0))
            fail(key, "an array of 3 numbers in [0, 1]");
        out[i] = v[i].get<float>();
    }
    return out;
}

glm::vec4 ShaderParams::rgba(const std::string& key) const {
    const auto& v = mParams.at(key);
    if (!v.is_array() || v.size() != 4) fail(key, "an array of 4 numbers in [0, 1]");
    glm::vec4 out;
    for (int i = 0; i < 4; ++i) {
        if (!v[i].is_number() || !(v[i].get<double>() >= 0.0 && v[i].get<double>() <= 1.0))
            fail(key, "an array of 4 numbers in [0, 1]");
        out[i] = v[i].get<float>();
    }
    return out;
}

std::string ShaderParams::string(const std::string& key, const std::string& fallback) const {
    if (!has(key)) return fallback;
    const auto& v = mParams.at(key);
    if (!v.is_string()) fail(key, "a string");
    return v.get<std::string>();
}

int ShaderParams::axis(const std::string& key, int fallback) const {
    if (!has(key)) return fallback;
    const std::string a = string(key, "");
    if (a == "x") return 0;
    if (a == "y") return 1;
    if (a == "z") return 2;
    fail(key, "\"x\", \"y\" or \"z\", got \"" + a + "\"");
}

} // namespace metamer
