/// @file Registry.h
/// @brief Extension points registered by name (docs/design.md §"Extension points"): mesh readers,
/// surface shaders, ...
///
/// Each kind of plugin is an interface; a Registry<Interface> maps names to factories. Built-in
/// plugins register themselves from plugins/<kind>/<name>/ with a static Registrar.
#pragma once

#include <metamer/core/Error.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace metamer {

/// The edit distance used for "did you mean" hints.
size_t editDistance(const std::string& a, const std::string& b);
/// " (did you mean 'x'?)" for the closest candidate within a small distance, else "".
std::string didYouMean(const std::string& given, const std::vector<std::string>& candidates);

template <typename Interface, typename... Args> class Registry {
public:
    using Factory = std::function<std::unique_ptr<Interface>(Args...)>;

    static Registry& instance() {
        static Registry sRegistry;
        return sRegistry;
    }

    void add(const std::string& name, Factory factory) { mFactories[name] = std::move(factory); }

    bool contains(const std::string& name) const { return mFactories.count(name) != 0; }

    std::vector<std::string> names() const {
        std::vector<std::string> out;
        for (const auto& kv : mFactories)
            out.push_back(kv.first);
        return out;
    }

    /// Creates the plugin called name; kind ("shader") is used in the error message.
    std::unique_ptr<Interface> create(const std::string& kind, const std::string& name,
                                      Args... args) const {
        const auto it = mFactories.find(name);
        if (it == mFactories.end()) {
            std::string known;
            for (const auto& n : names())
                known += (known.empty() ? "" : ", ") + n;
            throw InputError("unknown " + kind + " '" + name + "'" + didYouMean(name, names()) +
                             "; known: " + known);
        }
        return it->second(std::forward<Args>(args)...);
    }

private:
    std::map<std::string, Factory> mFactories;
};

/// Registers a factory at static-initialisation time.
template <typename RegistryT> struct Registrar {
    Registrar(const std::string& name, typename RegistryT::Factory factory) {
        RegistryT::instance().add(name, std::move(factory));
    }
};

} // namespace metamer
