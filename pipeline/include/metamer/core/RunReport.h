/// @file RunReport.h
/// @brief The machine-readable run report every tool writes with --report FILE.json.
///
/// One report per process: tool, version, command line, inputs, outputs, counts (voxels, objects,
/// ...), seconds per stage under stable stage names, peak RSS. Benchmarks and pipelines read it.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace metamer {

class RunReport {
public:
    /// The process-wide report.
    static RunReport& current();

    void setTool(const std::string& tool, const std::vector<std::string>& commandLine);
    void addInput(const std::string& path);
    void addOutput(const std::string& path);
    /// Sets a named count (e.g. "surface_voxels"); the last value wins.
    void setCount(const std::string& key, uint64_t value);
    /// Sets a named figure (e.g. "voxel_size_mm_x").
    void setValue(const std::string& key, double value);
    /// Adds seconds to a stage; stages keep the order of their first appearance.
    void addStageSeconds(const std::string& stage, double seconds);
    double stageSeconds(const std::string& stage) const;
    uint64_t count(const std::string& key) const;

    /// The report as JSON text.
    std::string toJson() const;
    /// Writes the JSON atomically to path.
    void write(const std::string& path) const;

private:
    std::string mTool;
    std::vector<std::string> mCommandLine, mInputs, mOutputs;
    std::vector<std::pair<std::string, uint64_t>> mCounts;
    std::vector<std::pair<std::string, double>> mValues;
    std::vector<std::pair<std::string, double>> mStages;
    std::chrono::steady_clock::time_point mStart = std::chrono::steady_clock::now();
};

/// Times a scope as one stage of the current run report, and prints it with -v.
class StageTimer {
public:
    explicit StageTimer(std::string stage);
    ~StageTimer();
    StageTimer(const StageTimer&) = delete;
    StageTimer& operator=(const StageTimer&) = delete;
    /// Seconds so far.
    double elapsed() const;

private:
    std::string mStage;
    std::chrono::steady_clock::time_point mStart;
};

} // namespace metamer
