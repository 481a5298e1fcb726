/// @file Cgats.h
/// @brief CGATS.17 / IT8 text tables (ArgyllCMS .ti1/.ti3), read and written with lcms2's IT8
/// API. Column conventions of the colour stage: CMYK_C CMYK_M CMYK_Y CMYK_K (0..100), GAMMA
/// (0..100, the white-to-clear fraction), XYZ_X XYZ_Y XYZ_Z (Y of the white ≈ 100) and/or
/// LAB_L LAB_A LAB_B, ALPHA (absolute α, 0..1).
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace metamer {

/// One CGATS table, all values kept as the strings of the file.
struct CgatsTable {
    std::string sheetType; ///< first line of the file, e.g. "CTI1", "CTI3"
    /// Header keywords in file order (DESCRIPTOR, ORIGINATOR, COLOR_REP, …), without quotes.
    std::vector<std::pair<std::string, std::string>> properties;
    std::vector<std::string> fields;            ///< DATA_FORMAT column names
    std::vector<std::vector<std::string>> rows; ///< DATA, one string per field
    std::string source;                         ///< file name for messages

    /// Index of the column named field, -1 if absent.
    int column(const std::string& field) const;
    /// True if the column exists.
    bool has(const std::string& field) const;
    /// The value of field in row as a number; InputError naming the file, the sample (SAMPLE_ID
    /// when present, else the row number) and the field if the column is absent or the value
    /// is not a number.
    double number(size_t row, const std::string& field) const;
};

/// Reads a CGATS file. InputError naming the file (and the line, when lcms2 reports one) on
/// malformed input, or when a DATA row has the wrong number of values.
CgatsTable readCgats(const std::string& path);

/// Writes table as CGATS text, atomically (AtomicOutput): the file appears complete or not at
/// all. Numbers are written as the strings in rows, so the output is deterministic.
void writeCgats(const std::string& path, const CgatsTable& table);

} // namespace metamer
