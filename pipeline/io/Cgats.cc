// CGATS tables through lcms2's IT8 parser and writer. lcms reports syntax errors through a
// per-context log handler ("FILE: Line N, ..."), which is captured here and rethrown as an
// InputError, so a malformed file names itself and the offending line.
#include <metamer/io/Cgats.h>

#include <metamer/core/AtomicOutput.h>
#include <metamer/core/Error.h>

#include <lcms2.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <memory>

namespace metamer {

namespace {

/// An lcms context whose error messages are collected instead of printed.
struct CapturingContext {
    std::string message;
    cmsContext context = nullptr;

    CapturingContext() {
        context = cmsCreateContext(nullptr, this);
        cmsSetLogErrorHandlerTHR(context, &CapturingContext::handler);
    }
    ~CapturingContext() { cmsDeleteContext(context); }
    CapturingContext(const CapturingContext&) = delete;
    CapturingContext& operator=(const CapturingContext&) = delete;

    static void handler(cmsContext ctx, cmsUInt32Number, const char* text) {
        auto* self = static_cast<CapturingContext*>(cmsGetContextUserData(ctx));
        if (self && self->message.empty()) self->message = text ? text : "";
    }
};

struct It8Deleter {
    void operator()(void* h) const {
        if (h) cmsIT8Free(h);
    }
};
using It8Handle = std::unique_ptr<void, It8Deleter>;

/// lcms stores keywords it does not know with the value as given; strip quotes it left.
std::string unquote(std::string s) {
    if (s.size() >= 2 && s.front() == '"' && s.back() == '"') s = s.substr(1, s.size() - 2);
    return s;
}

} // namespace

int CgatsTable::column(const std::string& field) const {
    for (size_t i = 0; i < fields.size(); ++i)
        if (fields[i] == field) return int(i);
    return -1;
}

bool CgatsTable::has(const std::string& field) const {
    return column(field) >= 0;
}

double CgatsTable::number(size_t row, const std::string& field) const {
    const int c = column(field);
    const int idColumn = column("SAMPLE_ID");
    auto sample = [&] {
        if (idColumn >= 0 && row < rows.size()) return "sample " + rows[row][size_t(idColumn)];
        return "row " + std::to_string(row + 1);
    };
    if (c < 0) throw InputError(source + ": no column " + field + " (needed for " + sample() + ")");
    if (row >= rows.size())
        throw InputError(source + ": " + sample() + " does not exist (the file has " +
                         std::to_string(rows.size()) + " samples)");
    const std::string& text = rows[row][size_t(c)];
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
        throw InputError(source + ": " + sample() + ", field " + field + ": '" + text +
                         "' is not a number");
    return v;
}

CgatsTable readCgats(const std::string& path) {
    {
        std::ifstream probe(path, std::ios::binary);
        if (!probe) throw InputError("read CGATS: " + path + ": cannot open the file");
    }
    CapturingContext ctx;
    It8Handle it8(cmsIT8LoadFromFile(ctx.context, path.c_str()));
    if (!it8) {
        std::string why = ctx.message.empty() ? "not a CGATS file" : ctx.message;
        // lcms prefixes its messages with the file name already; avoid saying it twice.
        if (why.rfind(path, 0) == 0) throw InputError("read CGATS: " + why);
        throw InputError("read CGATS: " + path + ": " + why);
    }
    if (cmsIT8TableCount(it8.get()) < 1) throw InputError("read CGATS: " + path + ": no table");
    cmsIT8SetTable(it8.get(), 0);

    CgatsTable table;
    table.source = path;
    if (const char* sheet = cmsIT8GetSheetType(it8.get())) table.sheetType = sheet;

    char** names = nullptr;
    const cmsUInt32Number nProps = cmsIT8EnumProperties(it8.get(), &names);
    for (cmsUInt32Number i = 0; i < nProps; ++i) {
        const std::string key = names[i];
        if (key == "NUMBER_OF_FIELDS" || key == "NUMBER_OF_SETS") continue;
        const char* value = cmsIT8GetProperty(it8.get(), names[i]);
        table.properties.emplace_back(key, unquote(value ? value : ""));
    }

    char** samples = nullptr;
    const int nFields = cmsIT8EnumDataFormat(it8.get(), &samples);
    if (nFields <= 0 || !samples)
        throw InputError("read CGATS: " + path + ": no DATA_FORMAT section");
    for (int i = 0; i < nFields; ++i) {
        if (!samples[i])
            throw InputError("read CGATS: " + path +
                             ": DATA_FORMAT names fewer fields than "
                             "NUMBER_OF_FIELDS says");
        table.fields.emplace_back(samples[i]);
    }

    const double nSetsValue = cmsIT8GetPropertyDbl(it8.get(), "NUMBER_OF_SETS");
    const int nSets = int(nSetsValue);
    for (int r = 0; r < nSets; ++r) {
        std::vector<std::string> row(static_cast<size_t>(nFields));
        for (int c = 0; c < nFields; ++c) {
            const char* v = cmsIT8GetDataRowCol(it8.get(), r, c);
            if (!v)
                throw InputError("read CGATS: " + path + ": DATA row " + std::to_string(r + 1) +
                                 " has no value for " + table.fields[size_t(c)] +
                                 " (NUMBER_OF_SETS says " + std::to_string(nSets) + ")");
            row[size_t(c)] = v;
        }
        table.rows.push_back(std::move(row));
    }
    return table;
}

void writeCgats(const std::string& path, const CgatsTable& table) {
    CapturingContext ctx;
    It8Handle it8(cmsIT8Alloc(ctx.context));
    if (!it8) throw Error("write CGATS: " + path + ": out of memory");
    auto fail = [&](const std::string& what) {
        throw Error("write CGATS: " + path + ": " + what +
                    (ctx.message.empty() ? "" : " (" + ctx.message + ")"));
    };
    cmsIT8SetSheetType(it8.get(), table.sheetType.empty() ? "CGATS.17" : table.sheetType.c_str());
    for (const auto& [key, value] : table.properties)
        if (!cmsIT8SetPropertyStr(it8.get(), key.c_str(), value.c_str()))
            fail("cannot set property " + key);
    cmsIT8SetPropertyDbl(it8.get(), "NUMBER_OF_FIELDS", double(table.fields.size()));
    for (size_t i = 0; i < table.fields.size(); ++i)
        if (!cmsIT8SetDataFormat(it8.get(), int(i), table.fields[i].c_str()))
            fail("cannot declare field " + table.fields[i]);
    cmsIT8SetPropertyDbl(it8.get(), "NUMBER_OF_SETS", double(table.rows.size()));
    for (size_t r = 0; r < table.rows.size(); ++r) {
        if (table.rows[r].size() != table.fields.size())
            fail("row " + std::to_string(r + 1) + " has " + std::to_string(table.rows[r].size()) +
                 " values for " + std::to_string(table.fields.size()) + " fields");
        for (size_t c = 0; c < table.fields.size(); ++c)
            if (!cmsIT8SetDataRowCol(it8.get(), int(r), int(c), table.rows[r][c].c_str()))
                fail("cannot set row " + std::to_string(r + 1));
    }
    cmsUInt32Number bytes = 0;
    if (!cmsIT8SaveToMem(it8.get(), nullptr, &bytes)) fail("cannot serialise the table");
    std::string text(bytes, '\0');
    if (!cmsIT8SaveToMem(it8.get(), text.data(), &bytes)) fail("cannot serialise the table");
    while (!text.empty() && text.back() == '\0')
        text.pop_back();

    writeFileAtomically(path, text, "write CGATS: " + path);
}

} // namespace metamer
