// Reading a job's ConfigFile.xml in tests: the text of its tags, and its geometry fields.
#pragma once

#include <map>
#include <regex>
#include <string>
#include <vector>

namespace metamer {
namespace test {

/// Every <tag>…</tag> text, in order.
inline std::vector<std::string> xmlValues(const std::string& xml, const std::string& tag) {
    const std::regex re("<" + tag + ">([^<]*)</" + tag + ">");
    std::vector<std::string> out;
    for (auto it = std::sregex_iterator(xml.begin(), xml.end(), re); it != std::sregex_iterator();
         ++it)
        out.push_back((*it)[1].str());
    return out;
}

/// The text of the first <tag>…</tag>, or "" if absent.
inline std::string xmlValue(const std::string& xml, const std::string& tag) {
    const std::vector<std::string> v = xmlValues(xml, tag);
    return v.empty() ? std::string() : v.front();
}

/// The job's resolution, layer and size fields, by tag: one EXPECT_EQ compares them all.
inline std::map<std::string, std::string> configGeometry(const std::string& xml) {
    std::map<std::string, std::string> out;
    for (const char* tag :
         {"XDpi", "YDpi", "SliceThicknessNanoMeter", "SliceWidth", "SliceHeight", "NumberOfSlices"})
        out[tag] = xmlValue(xml, tag);
    return out;
}

/// What configGeometry gives for the J5 test job: a 2.54 × 1.27 × 0.75 mm box on
/// printers/j5.json is 30 × 15 pixels at 300 × 300 dpi, 40 layers of 18.75 µm.
inline std::map<std::string, std::string> j5BoxGeometry() {
    return {{"XDpi", "300"},      {"YDpi", "300"},       {"SliceThicknessNanoMeter", "18750"},
            {"SliceWidth", "30"}, {"SliceHeight", "15"}, {"NumberOfSlices", "40"}};
}

} // namespace test
} // namespace metamer
