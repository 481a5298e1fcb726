// The metamer command: dispatches to one tool per file; maps errors to exit codes.
#include "Cli.h"
#include "Tools.h"

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/RunReport.h>
#include <metamer/core/Version.h>

#include <openvdb/Exceptions.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cstdio>
#include <fmt/format.h>
#include <memory>
#include <new>

namespace metamer {
namespace cli {

namespace {
std::vector<std::pair<int, ToolSpec (*)()>>& registrations() {
    static std::vector<std::pair<int, ToolSpec (*)()>> sRegistrations;
    return sRegistrations;
}
} // namespace

ToolRegistration::ToolRegistration(int order, ToolSpec (*make)()) {
    registrations().emplace_back(order, make);
}

const std::vector<ToolSpec>& tools() {
    static const std::vector<ToolSpec> sTools = [] {
        auto regs = registrations();
        std::stable_sort(regs.begin(), regs.end(),
                         [](const auto& a, const auto& b) { return a.first < b.first; });
        std::vector<ToolSpec> t;
        for (const auto& r : regs)
            t.push_back(r.second());
        return t;
    }();
    return sTools;
}

namespace {

void printOverview() {
    std::string s = "metamer " + std::string(kVersion) +
                    " — 3D printing colour and translucency\n\nUsage: metamer <tool> [options] "
                    "inputs...\n       metamer help <tool>\n       metamer --version\n\nTools:\n";
    for (const auto& t : tools()) {
        s += fmt::format("  {:<12} {}\n", t.name, t.summary);
    }
    std::fputs(s.c_str(), stdout);
}

const ToolSpec* findTool(const std::string& name) {
    for (const auto& t : tools())
        if (t.name == name) return &t;
    return nullptr;
}

std::vector<std::string> toolNames() {
    std::vector<std::string> names;
    for (const auto& t : tools())
        names.push_back(t.name);
    return names;
}

int runTool(const ToolSpec& tool, const std::vector<std::string>& argv) {
    const Args args = parse(tool, argv);
    if (args.has("help")) {
        std::fputs(helpText(tool).c_str(), stdout);
        return 0;
    }
    if (args.has("quiet")) setVerbosity(Verbosity::Quiet);
    if (args.has("verbose")) setVerbosity(Verbosity::Verbose);
    std::unique_ptr<tbb::global_control> threads;
    if (args.has("threads")) {
        const int n = args.integer("threads");
        if (n < 1) throw UsageError("--threads must be at least 1");
        threads = std::make_unique<tbb::global_control>(
            tbb::global_control::max_allowed_parallelism, size_t(n));
    }
    if (const auto report = args.optional("report")) {
        checkOutputPath(*report, args.positional(), "--report");
        if (const auto output = args.optional("output"))
            checkDistinctOutputs({{"--output", *output}, {"--report", *report}});
    }
    RunReport::current().setTool(tool.name, args.commandLine());
    // The library's messages state the problem and the file; the tool's name goes in front
    // here, once, for whichever stage of a tool raised it.
    auto named = [&](const char* message) {
        const std::string m = message;
        return m.rfind(tool.name + ":", 0) == 0 ? m : tool.name + ": " + m;
    };
    int status = 0;
    try {
        status = tool.run(args);
    } catch (const UsageError& e) {
        throw UsageError(named(e.what()));
    } catch (const InputError& e) {
        throw InputError(named(e.what()));
    } catch (const Error& e) {
        throw Error(named(e.what()));
    }
    if (const auto report = args.optional("report")) RunReport::current().write(*report);
    return status;
}

} // namespace

int main(int argc, char** argv) {
    installInterruptCleanup();
    std::vector<std::string> all(argv + 1, argv + argc);
    try {
        if (all.empty()) {
            printOverview();
            return 2;
        }
        const std::string& first = all[0];
        if (first == "--version" || first == "version") {
            std::printf("metamer %s\n", kVersion);
            return 0;
        }
        if (first == "help" || first == "--help" || first == "-h") {
            if (all.size() == 1) {
                printOverview();
                return 0;
            }
            const bool man = all.size() == 3 && all[1] == "--man";
            const std::string name = man ? all[2] : all[1];
            const ToolSpec* t = findTool(name);
            if (!t || (all.size() > 2 && !man))
                throw UsageError("metamer help: unknown tool '" + name + "'" +
                                 didYouMean(name, toolNames()));
            std::fputs((man ? manPage(*t) : helpText(*t)).c_str(), stdout);
            return 0;
        }
        const ToolSpec* tool = findTool(first);
        if (!tool)
            throw UsageError("unknown tool '" + first + "'" + didYouMean(first, toolNames()) +
                             "; see 'metamer help'");
        return runTool(*tool, std::vector<std::string>(all.begin() + 1, all.end()));
    } catch (const UsageError& e) {
        std::fprintf(stderr, "metamer: %s\n", e.what());
        return 2;
    } catch (const Error& e) {
        std::fprintf(stderr, "metamer: error: %s\n", e.what());
        return 1;
    } catch (const openvdb::Exception& e) {
        // OpenVDB's messages can quote what a damaged file declares (a 1 GB type name).
        std::fprintf(stderr, "metamer: error: %s\n", excerpt(e.what(), 300).c_str());
        return 1;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "metamer: error: out of memory; try a larger --voxel\n");
        return 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "metamer: internal error: %s\n", excerpt(e.what(), 300).c_str());
        return 1;
    }
}

} // namespace cli
} // namespace metamer

int main(int argc, char** argv) {
    return metamer::cli::main(argc, argv);
}
