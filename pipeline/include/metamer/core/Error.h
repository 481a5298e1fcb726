/// @file Error.h
/// @brief The one exception hierarchy thrown at Metamer's API boundaries.
///
/// Messages name the operation, the file (and line, for text formats) and what was expected,
/// e.g. "read mesh: bunny.ply: face 12 refers to vertex 900, but the file has 453 vertices".
/// The CLI maps InputError and Error to exit status 1 and UsageError to exit status 2.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>
#include <string_view>

namespace metamer {

/// Base of every error Metamer throws on purpose (exit status 1).
class Error : public std::runtime_error {
public:
    explicit Error(const std::string& message) : std::runtime_error(message) {}
};

/// A file or value given by the user is broken, missing, or impossible to process (exit 1).
class InputError : public Error {
public:
    explicit InputError(const std::string& message) : Error(message) {}
};

/// The command line is malformed: unknown option, missing argument (exit 2).
class UsageError : public Error {
public:
    explicit UsageError(const std::string& message) : Error(message) {}
};

/// What a message may quote of a file's contents (a name, a type, a library's message that
/// echoes them): at most maxBytes of text, control bytes and broken UTF-8 escaped as \xNN, and
/// past the limit "… (N bytes)". A damaged file can declare a 1 GB string; its error message
/// must stay one line.
std::string excerpt(std::string_view text, size_t maxBytes = 120);

} // namespace metamer
