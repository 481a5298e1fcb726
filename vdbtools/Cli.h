/// @file Cli.h
/// @brief The command-line table: every tool declares its options once; parsing, `metamer help
/// <tool>` and the manual pages are generated from that declaration, so they cannot drift.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace metamer {
namespace cli {

struct OptionSpec {
    std::string name;     ///< long name without dashes, e.g. "voxel"
    char shortName = 0;   ///< e.g. 'o', or 0
    std::string argument; ///< e.g. "X,Y,Z"; empty for a flag
    std::string help;     ///< one or two sentences, with units and default
};

class Args;

struct ToolSpec {
    std::string name;
    std::string summary;             ///< one line
    std::string synopsis;            ///< e.g. "[options] MESH|SCENE... -o surface.vdb"
    std::string description;         ///< paragraphs for help and the manual page
    std::vector<OptionSpec> options; ///< tool-specific; the common ones are added
    size_t minPositional = 0;
    size_t maxPositional = 0; ///< SIZE_MAX for any number
    std::function<int(const Args&)> run;
};

/// The parsed command line of one tool.
class Args {
public:
    bool has(const std::string& name) const { return mValues.count(name) != 0; }
    /// The option's argument (the last given); throws UsageError if absent.
    const std::string& get(const std::string& name) const;
    std::optional<std::string> optional(const std::string& name) const;
    const std::vector<std::string>& positional() const { return mPositional; }
    /// The full command line, as given.
    const std::vector<std::string>& commandLine() const { return mCommandLine; }
    /// The command line without options that do not change outputs (-v, -q, --threads,
    /// --report): recorded in output metadata so equal work gives equal bytes.
    std::string outputCommandLine() const;
    /// The same without the named options (long names) and their values.
    std::string outputCommandLine(const std::vector<std::string>& without) const;
    /// The options that change outputs, (name, value) in command-line order (value "" for a
    /// flag), without the named ones: what a job's identity hash covers.
    std::vector<std::pair<std::string, std::string>>
    outputOptions(const std::vector<std::string>& without) const;

    /// Parses "a,b,c" into numbers; throws UsageError naming the option.
    std::vector<double> numbers(const std::string& name, size_t count) const;
    double number(const std::string& name) const;
    int integer(const std::string& name) const;
    /// A non-negative whole number (a seed, a count); throws UsageError naming the option.
    uint64_t unsignedInteger(const std::string& name) const;

private:
    friend Args parse(const ToolSpec&, const std::vector<std::string>&);
    std::map<std::string, std::vector<std::string>> mValues;
    std::vector<std::string> mPositional;
    std::vector<std::string> mCommandLine;
    struct Token {
        std::string text;
        bool affectsOutput = true;
        std::string option;   ///< the option's long name for it and its value; "" positional
        bool isValue = false; ///< the value of the option before it
    };
    std::vector<Token> mTokens;
};

/// "N" → N, a non-negative whole number, for options whose values have parts (e.g. WxH);
/// throws UsageError naming --option and the text.
uint64_t parseUnsigned(const std::string& option, const std::string& text);

/// The options every tool takes.
const std::vector<OptionSpec>& commonOptions();

/// Parses argv (after the tool name) against spec; throws UsageError with a "did you mean".
Args parse(const ToolSpec& spec, const std::vector<std::string>& argv);

/// Help text of a tool, generated from its spec.
std::string helpText(const ToolSpec& spec);
/// The tool's manual page in roff (man(7)).
std::string manPage(const ToolSpec& spec);

/// Every registered tool, in pipeline order.
const std::vector<ToolSpec>& tools();

/// Registers a tool from its own file, so adding a tool edits no shared file:
/// `static const ToolRegistration sRegistration(20, distanceTool);` — order places it in
/// `metamer help` (pipeline order: 10 voxelize, 20 distance, 30… colour, 50… halftone/export,
/// 70 print, 90 info).
struct ToolRegistration {
    ToolRegistration(int order, ToolSpec (*make)());
};

} // namespace cli
} // namespace metamer
