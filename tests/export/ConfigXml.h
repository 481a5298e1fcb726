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

} // namespace test
} // namespace metamer
