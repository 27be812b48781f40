#pragma once
/// \file
/// Host-side error reporting for libraries: they return a Status; only a CLI decides to exit.

#include <string>
#include <utility>

namespace kiln {

class [[nodiscard]] Status {
  public:
    Status() = default;
    static Status success() { return {}; }
    static Status error(std::string message) {
        Status s;
        s.failed_ = true;
        s.message_ = std::move(message);
        return s;
    }
    bool ok() const { return !failed_; }
    explicit operator bool() const { return ok(); }
    const std::string& message() const { return message_; }

  private:
    bool failed_ = false;
    std::string message_;
};

/// Evaluates a Status expression and returns it from the enclosing function when it failed.
#define KILN_TRY(expr)                                                                             \
    do {                                                                                           \
        ::kiln::Status kiln_try_status_ = (expr);                                                  \
        if (!kiln_try_status_.ok()) return kiln_try_status_;                                       \
    } while (0)

} // namespace kiln
