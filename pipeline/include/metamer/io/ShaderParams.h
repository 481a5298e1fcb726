/// @file ShaderParams.h
/// @brief Strict reading of a shader's JSON parameters: unknown keys and wrong types are errors
/// that name where they are ("scene.json: objects[0].shader.axis") with a "did you mean" hint.
#pragma once

#include <metamer/core/Error.h>
#include <metamer/core/Registry.h>

#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace metamer {

class ShaderParams {
public:
    /// Checks that every key of params is one of known.
    ShaderParams(const nlohmann::json& params, std::string where, std::vector<std::string> known);

    bool has(const std::string& key) const { return mParams.contains(key); }
    /// A finite number (required unless a fallback is given).
    double number(const std::string& key) const;
    double number(const std::string& key, double fallback) const;
    /// A number in [0, 1].
    float unitNumber(const std::string& key) const;
    float unitNumber(const std::string& key, float fallback) const;
    /// A 3- or 4-array of numbers in [0, 1].
    glm::vec3 rgb(const std::string& key) const;
    glm::vec4 rgba(const std::string& key) const;
    /// A string.
    std::string string(const std::string& key, const std::string& fallback) const;
    /// An axis given as "x", "y" or "z" → 0, 1, 2.
    int axis(const std::string& key, int fallback) const;

private:
    [[noreturn]] void fail(const std::string& key, const std::string& what) const;
    const nlohmann::json& mParams;
    std::string mWhere;
};

} // namespace metamer
