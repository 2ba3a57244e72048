#pragma once
/// @file
/// @brief Wall-clock accounting of the phases of a computation.

#include <chrono>

namespace tangle {

/// Adds the wall time of its own lifetime to a total, in seconds.
class ScopedTimer {
  public:
    explicit ScopedTimer(double& total) noexcept
        : m_total(total), m_start(std::chrono::steady_clock::now()) {}
    ~ScopedTimer() {
        m_total +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
    }
    ScopedTimer(const ScopedTimer&) = delete;
    ScopedTimer& operator=(const ScopedTimer&) = delete;

  private:
    double& m_total;
    std::chrono::steady_clock::time_point m_start;
};

} // namespace tangle
