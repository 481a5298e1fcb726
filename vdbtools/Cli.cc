#include "Cli.h"

#include <metamer/core/Error.h>
#include <metamer/core/Registry.h>
#include <metamer/core/Version.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>

namespace metamer {
namespace cli {

const std::vector<OptionSpec>& commonOptions() {
    static const std::vector<OptionSpec> sCommon = {
        {"verbose", 'v', "", "Print per-stage timings and details."},
        {"quiet", 'q', "", "Print nothing but errors."},
        {"threads", 0, "N",
         "Use at most N threads (default: all cores). Outputs are the same "
         "for any N."},
        {"report", 0, "FILE.json",
         "Write a machine-readable run report: tool, version, command "
         "line, inputs, outputs, counts, seconds per stage, peak RSS."},
        {"help", 'h', "", "Show this help."},
    };
    return sCommon;
}

namespace {
bool affectsOutput(const std::string& name) {
    return name != "verbose" && name != "quiet" && name != "threads" && name != "report" &&
           name != "help";
}

const OptionSpec* findLong(const ToolSpec& spec, const std::string& name) {
    for (const auto& o : spec.options)
        if (o.name == name) return &o;
    for (const auto& o : commonOptions())
        if (o.name == name) return &o;
    return nullptr;
}

const OptionSpec* findShort(const ToolSpec& spec, char c) {
    for (const auto& o : spec.options)
        if (o.shortName == c) return &o;
    for (const auto& o : commonOptions())
        if (o.shortName == c) return &o;
    return nullptr;
}

std::vector<std::string> allNames(const ToolSpec& spec) {
    std::vector<std::string> names;
    for (const auto& o : spec.options)
        names.push_back("--" + o.name);
    for (const auto& o : commonOptions())
        names.push_back("--" + o.name);
    return names;
}

std::string quote(const std::string& s) {
    if (s.find_first_of(" \t'\"\\$") == std::string::npos && !s.empty()) return s;
    std::string out = "'";
    for (char c : s)
        out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
}
} // namespace

const std::string& Args::get(const std::string& name) const {
    const auto it = mValues.find(name);
    if (it == mValues.end() || it->second.empty()) throw UsageError("missing option --" + name);
    return it->second.back();
}

std::optional<std::string> Args::optional(const std::string& name) const {
    const auto it = mValues.find(name);
    if (it == mValues.end() || it->second.empty()) return std::nullopt;
    return it->second.back();
}

std::string Args::outputCommandLine() const {
    return outputCommandLine({});
}

std::string Args::outputCommandLine(const std::vector<std::string>& without) const {
    std::string out = "metamer";
    for (const Token& t : mTokens)
        if (t.affectsOutput && std::find(without.begin(), without.end(), t.option) == without.end())
            out += " " + quote(t.text);
    return out;
}

std::vector<std::pair<std::string, std::string>>
Args::outputOptions(const std::vector<std::string>& without) const {
    std::vector<std::pair<std::string, std::string>> out;
    for (size_t k = 0; k < mTokens.size(); ++k) {
        const Token& t = mTokens[k];
        if (t.option.empty() || t.isValue || !t.affectsOutput ||
            std::find(without.begin(), without.end(), t.option) != without.end())
            continue;
        // A valued option is its "--name" token followed by its value's.
        const bool valued = k + 1 < mTokens.size() && mTokens[k + 1].isValue;
        out.emplace_back(t.option, valued ? mTokens[++k].text : std::string());
    }
    return out;
}

std::vector<double> Args::numbers(const std::string& name, size_t count) const {
    const std::string& text = get(name);
    std::vector<double> out;
    std::stringstream ss(text);
    std::string item;
    while (std::getline(ss, item, ',')) {
        char* end = nullptr;
        const double v = std::strtod(item.c_str(), &end);
        if (item.empty() || end != item.c_str() + item.size() || !std::isfinite(v))
            throw UsageError("--" + name + " " + text + ": '" + item + "' is not a number");
        out.push_back(v);
    }
    if (out.size() != count)
        throw UsageError("--" + name + " " + text + ": expected " + std::to_string(count) +
                         " comma-separated numbers");
    return out;
}

double Args::number(const std::string& name) const {
    return numbers(name, 1)[0];
}

int Args::integer(const std::string& name) const {
    const std::string& text = get(name);
    char* end = nullptr;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || end != text.c_str() + text.size() || v < -2147483647L || v > 2147483647L)
        throw UsageError("--" + name + " " + text + ": expected an integer");
    return int(v);
}

uint64_t parseUnsigned(const std::string& option, const std::string& text) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(text.c_str(), &end, 10);
    if (text.empty() || text[0] == '-' || text[0] == '+' || end != text.c_str() + text.size() ||
        errno == ERANGE)
        throw UsageError("--" + option + " " + text + ": expected a non-negative integer");
    return uint64_t(v);
}

uint64_t Args::unsignedInteger(const std::string& name) const {
    return parseUnsigned(name, get(name));
}

Args parse(const ToolSpec& spec, const std::vector<std::string>& argv) {
    Args args;
    args.mCommandLine.push_back("metamer");
    args.mCommandLine.push_back(spec.name);
    args.mTokens.push_back({spec.name, true, ""});
    bool optionsDone = false;
    for (size_t k = 0; k < argv.size(); ++k) {
        const std::string& token = argv[k];
        args.mCommandLine.push_back(token);
        if (optionsDone || token == "-" || token.size() < 2 || token[0] != '-') {
            args.mPositional.push_back(token);
            args.mTokens.push_back({token, true, ""});
            continue;
        }
        if (token == "--") {
            optionsDone = true;
            continue;
        }
        const OptionSpec* opt = nullptr;
        std::string value;
        bool hasInlineValue = false;
        if (token[1] == '-') {
            std::string name = token.substr(2);
            const size_t eq = name.find('=');
            if (eq != std::string::npos) {
                value = name.substr(eq + 1);
                name = name.substr(0, eq);
                hasInlineValue = true;
            }
            opt = findLong(spec, name);
            if (!opt)
                throw UsageError(spec.name + ": unknown option --" + name +
                                 didYouMean("--" + name, allNames(spec)) + "; see 'metamer help " +
                                 spec.name + "'");
        } else {
            if (token.size() != 2)
                throw UsageError(spec.name + ": unknown option " + token +
                                 " (short options take one letter; long ones need --)");
            opt = findShort(spec, token[1]);
            if (!opt)
                throw UsageError(spec.name + ": unknown option " + token + "; see 'metamer help " +
                                 spec.name + "'");
        }
        if (opt->argument.empty()) {
            if (hasInlineValue)
                throw UsageError(spec.name + ": --" + opt->name + " takes no value");
            args.mValues[opt->name].push_back("");
            args.mTokens.push_back({token, affectsOutput(opt->name), opt->name});
            continue;
        }
        if (!hasInlineValue) {
            if (k + 1 >= argv.size())
                throw UsageError(spec.name + ": --" + opt->name + " needs " + opt->argument);
            value = argv[++k];
            args.mCommandLine.push_back(value);
        }
        args.mValues[opt->name].push_back(value);
        args.mTokens.push_back({"--" + opt->name, affectsOutput(opt->name), opt->name});
        args.mTokens.push_back({value, affectsOutput(opt->name), opt->name, true});
    }
    if (args.has("help")) return args;
    if (args.mPositional.size() < spec.minPositional)
        throw UsageError(spec.name + ": missing input; usage: metamer " + spec.name + " " +
                         spec.synopsis);
    if (args.mPositional.size() > spec.maxPositional)
        throw UsageError(spec.name + ": too many inputs (" +
                         std::to_string(args.mPositional.size()) + "); usage: metamer " +
                         spec.name + " " + spec.synopsis);
    return args;
}

namespace {
std::string optionLine(const OptionSpec& o) {
    std::string s = "  ";
    s += o.shortName ? std::string("-") + o.shortName + ", " : "    ";
    s += "--" + o.name;
    if (!o.argument.empty()) s += " " + o.argument;
    return s;
}

std::string wrap(const std::string& text, size_t indent, size_t width) {
    std::string out, line;
    std::stringstream words(text);
    std::string w;
    const std::string pad(indent, ' ');
    while (words >> w) {
        if (!line.empty() && line.size() + 1 + w.size() > width - indent) {
            out += pad + line + "\n";
            line.clear();
        }
        line += (line.empty() ? "" : " ") + w;
    }
    if (!line.empty()) out += pad + line + "\n";
    return out;
}

std::string roffEscape(const std::string& s) {
    std::string out;
    for (char c : s) {
        if (c == '\\')
            out += "\\e";
        else if (c == '-')
            out += "\\-";
        else
            out += c;
    }
    // A line starting with '.' or '\'' would be a roff request.
    if (!out.empty() && (out[0] == '.' || out[0] == '\'')) out = "\\&" + out;
    return out;
}
} // namespace

std::string helpText(const ToolSpec& spec) {
    std::string s = "metamer " + spec.name + " — " + spec.summary + "\n\nUsage: metamer " +
                    spec.name + " " + spec.synopsis + "\n\n";
    std::stringstream paragraphs(spec.description);
    std::string para;
    while (std::getline(paragraphs, para))
        s += para.empty() ? "\n" : wrap(para, 0, 100);
    s += "\nOptions:\n";
    auto add = [&](const OptionSpec& o) { s += optionLine(o) + "\n" + wrap(o.help, 8, 100); };
    for (const auto& o : spec.options)
        add(o);
    s += "\nCommon options:\n";
    for (const auto& o : commonOptions())
        add(o);
    s += "\nExit status: 0 success, 1 failure (the message names the file and the problem), "
         "2 usage error.\n";
    return s;
}

std::string manPage(const ToolSpec& spec) {
    std::string s =
        ".TH METAMER-" + spec.name + " 1 \"\" \"Metamer " + kVersion + "\" \"Metamer Manual\"\n";
    s += ".SH NAME\nmetamer\\-" + roffEscape(spec.name) + " \\- " + roffEscape(spec.summary) + "\n";
    s += ".SH SYNOPSIS\n.B metamer " + roffEscape(spec.name) + "\n" + roffEscape(spec.synopsis) +
         "\n";
    s += ".SH DESCRIPTION\n";
    std::stringstream paragraphs(spec.description);
    std::string para;
    while (std::getline(paragraphs, para))
        s += para.empty() ? ".PP\n" : roffEscape(para) + "\n";
    auto add = [&](const OptionSpec& o) {
        s += ".TP\n.B ";
        if (o.shortName) s += std::string("\\-") + o.shortName + ", ";
        s += "\\-\\-" + roffEscape(o.name);
        if (!o.argument.empty()) s += " \" \"\\fI" + roffEscape(o.argument) + "\\fR";
        s += "\n" + roffEscape(o.help) + "\n";
    };
    s += ".SH OPTIONS\n";
    for (const auto& o : spec.options)
        add(o);
    s += ".SH COMMON OPTIONS\n";
    for (const auto& o : commonOptions())
        add(o);
    s += ".SH EXIT STATUS\n0 on success, 1 on failure (with a message naming the file and the "
         "problem), 2 on a usage error.\n";
    s += ".SH SEE ALSO\nmetamer(1), vdb_print(1), vdb_view(1)\n";
    return s;
}

} // namespace cli
} // namespace metamer
