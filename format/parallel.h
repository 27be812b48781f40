#pragma once
/// \file
/// Host-side fan-out onto threads that survives memory pressure (kiln-compile --max-memory, a
/// container limit): a thread that cannot be started is run on the calling thread instead, and an
/// exception thrown by any part (std::bad_alloc) reaches the caller after every thread has joined,
/// rather than ending the process through std::terminate.

#include <cstdint>
#include <exception>
#include <system_error>
#include <thread>
#include <vector>

namespace kiln::format {

/// Calls body(i) for every i in [0, count): i = 0 on the calling thread, the others on their own
/// threads when those can be started (else on the calling thread, one after another, so `body`
/// must not wait for another part to begin). Rethrows the lowest-numbered part's exception.
template <class Body>
void run_on_threads(uint32_t count, Body&& body) {
    if (count == 0) return;
    std::vector<std::exception_ptr> errors(count);
    auto part = [&](uint32_t i) {
        try {
            body(i);
        } catch (...) {
            errors[i] = std::current_exception();
        }
    };
    std::vector<std::thread> workers;
    bool can_spawn = true;
    try {
        workers.reserve(count - 1);
    } catch (const std::bad_alloc&) {
        can_spawn = false;
    }
    for (uint32_t i = 1; i < count; ++i) {
        if (can_spawn) {
            try {
                workers.emplace_back(part, i);
                continue;
            } catch (const std::system_error&) { // EAGAIN: no memory for the stack
                can_spawn = false;
            }
        }
        part(i);
    }
    part(0);
    for (std::thread& w : workers) w.join();
    for (const std::exception_ptr& e : errors) {
        if (e) std::rethrow_exception(e);
    }
}

} // namespace kiln::format
