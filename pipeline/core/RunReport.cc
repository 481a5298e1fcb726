#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>
#include <metamer/core/Log.h>
#include <metamer/core/Memory.h>
#include <metamer/core/RunReport.h>
#include <metamer/core/Version.h>

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fmt/format.h>
#include <fstream>
#include <mutex>

namespace metamer {

namespace {
std::mutex sReportMutex;

template <typename T>
void setPair(std::vector<std::pair<std::string, T>>& list, const std::string& key, T value,
             bool add) {
    for (auto& [k, v] : list) {
        if (k == key) {
            v = add ? v + value : value;
            return;
        }
    }
    list.emplace_back(key, value);
}
} // namespace

RunReport& RunReport::current() {
    static RunReport sReport;
    return sReport;
}

void RunReport::setTool(const std::string& tool, const std::vector<std::string>& commandLine) {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    mTool = tool;
    mCommandLine = commandLine;
}
void RunReport::addInput(const std::string& path) {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    mInputs.push_back(path);
}
void RunReport::addOutput(const std::string& path) {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    mOutputs.push_back(path);
}
void RunReport::setCount(const std::string& key, uint64_t value) {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    setPair(mCounts, key, value, /*add=*/false);
}
void RunReport::setValue(const std::string& key, double value) {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    setPair(mValues, key, value, /*add=*/false);
}
void RunReport::addStageSeconds(const std::string& stage, double seconds) {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    setPair(mStages, stage, seconds, /*add=*/true);
}
double RunReport::stageSeconds(const std::string& stage) const {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    for (const auto& [k, v] : mStages)
        if (k == stage) return v;
    return 0.0;
}
uint64_t RunReport::count(const std::string& key) const {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    for (const auto& [k, v] : mCounts)
        if (k == key) return v;
    return 0;
}

std::string RunReport::toJson() const {
    const std::lock_guard<std::mutex> lock(sReportMutex);
    nlohmann::ordered_json j;
    j["tool"] = mTool;
    j["version"] = kVersion;
    j["command_line"] = mCommandLine;
    j["inputs"] = mInputs;
    j["outputs"] = mOutputs;
    nlohmann::ordered_json counts = nlohmann::ordered_json::object();
    for (const auto& [k, v] : mCounts)
        counts[k] = v;
    j["counts"] = counts;
    nlohmann::ordered_json values = nlohmann::ordered_json::object();
    for (const auto& [k, v] : mValues)
        values[k] = v;
    j["values"] = values;
    nlohmann::ordered_json stages = nlohmann::ordered_json::object();
    for (const auto& [k, v] : mStages)
        stages[k] = v;
    j["stage_seconds"] = stages;
    j["total_seconds"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
    j["peak_rss_bytes"] = peakRssBytes();
    return j.dump(2) + "\n";
}

void RunReport::write(const std::string& path) const {
    const std::string text = toJson();
    writeFileAtomically(path, text, "write report: " + path);
}

StageTimer::StageTimer(std::string stage)
    : mStage(std::move(stage)), mStart(std::chrono::steady_clock::now()) {}

StageTimer::~StageTimer() {
    const double s = elapsed();
    RunReport::current().addStageSeconds(mStage, s);
    logVerbose(fmt::format("  {:<16} {:9.3f} s", mStage, s));
}

double StageTimer::elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
}

} // namespace metamer
