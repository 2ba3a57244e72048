#pragma once
/// @file
/// @brief Optional shared-memory threads: loops over independent items run on OpenMP's threads
/// when the translation unit is compiled with OpenMP (-fopenmp; the CMake option
/// TANGLE_WITH_OPENMP), and serially otherwise, with the same results.
///
/// The library's threaded loops split their work by the data, never by the threads: items
/// computed into storage of their own and summed afterwards in the items' order (a contact
/// element's response, a total), items that share no entry of the global system added to it at
/// once (the fibres' elements, in runs coloured by the DOFs they share), a matrix's columns
/// shared out (SparseSystem::add_blocks), a factorisation's independent subtrees and the halves
/// of its wide separators cut by the pattern. Every sum therefore runs in the same order, and
/// the results are the same bit for bit for any number of threads.

#include <tangle/core/types.hpp>

#include <exception>
#include <mutex>

#if defined(_OPENMP)
#include <omp.h>
#endif

namespace tangle::parallel {

/// Whether this translation unit was compiled with OpenMP.
inline constexpr bool available =
#if defined(_OPENMP)
    true;
#else
    false;
#endif

/// Threads a parallel loop started now would use (1 without OpenMP).
inline int threads() noexcept {
#if defined(_OPENMP)
    return omp_get_max_threads();
#else
    return 1;
#endif
}

/// Index of the calling thread in the parallel loop it runs (0 outside any).
inline int thread_index() noexcept {
#if defined(_OPENMP)
    return omp_get_thread_num();
#else
    return 0;
#endif
}

/// Sets the threads of the following parallel loops of the calling thread (ignored without
/// OpenMP); returns the previous value.
inline int set_threads(int n) noexcept {
#if defined(_OPENMP)
    const int before = omp_get_max_threads();
    omp_set_num_threads(n > 0 ? n : 1);
    return before;
#else
    static_cast<void>(n);
    return 1;
#endif
}

/// Sets the thread count for the lifetime of the object, then restores it.
class ScopedThreads {
  public:
    explicit ScopedThreads(int n) noexcept : m_before(set_threads(n)) {}
    ~ScopedThreads() { set_threads(m_before); }
    ScopedThreads(const ScopedThreads&) = delete;
    ScopedThreads& operator=(const ScopedThreads&) = delete;

  private:
    int m_before;
};

namespace detail {

/// The first exception thrown by the calls run() makes on the threads of a parallel region,
/// rethrown on the calling thread after the region (rethrow()).
class FirstError {
  public:
    template<class F>
    void run(F&& f) noexcept {
        try {
            f();
        } catch (...) {
            const std::lock_guard<std::mutex> lock(m_mutex);
            if (!m_error) {
                m_error = std::current_exception();
            }
        }
    }
    void rethrow() const {
        if (m_error) {
            std::rethrow_exception(m_error);
        }
    }

  private:
    std::exception_ptr m_error;
    std::mutex m_mutex;
};

} // namespace detail

/// Calls f(i) for every i in [0, n), on the threads when there are at least @p min_items of
/// them (a parallel region costs a microsecond or two, an element's tangent a few), in chunks
/// of @p chunk (4: items of a few microseconds; 1: items of uneven, larger work) handed out as
/// threads come free. Iterations must be independent: each writes only its own items. An
/// exception thrown by f is rethrown on the calling thread after the loop (the first one
/// caught, when several threads throw).
template<class F>
void for_each(Index n, F&& f, Index min_items = 16, int chunk = 4) {
#if defined(_OPENMP)
    if (n >= min_items && omp_get_max_threads() > 1 && omp_in_parallel() == 0) {
        detail::FirstError error;
        const int c = chunk > 0 ? chunk : 1;
        _Pragma("omp parallel for schedule(dynamic, c)") for (Index i = 0; i < n; ++i) {
            error.run([&] { f(i); });
        }
        error.rethrow();
        return;
    }
#else
    static_cast<void>(min_items);
    static_cast<void>(chunk);
#endif
    for (Index i = 0; i < n; ++i) {
        f(i);
    }
}

/// Calls f(part, parts) once on each thread of one parallel region, parts the region's threads
/// (once, f(0, 1), without OpenMP, inside a parallel region or with one thread): for work split
/// into fixed shares, each thread its own (the columns of a matrix). An exception thrown by f
/// is rethrown on the calling thread after the region (the first one caught).
template<class F>
void for_each_part(F&& f) {
#if defined(_OPENMP)
    if (omp_get_max_threads() > 1 && omp_in_parallel() == 0) {
        detail::FirstError error;
        _Pragma("omp parallel") {
            error.run([&] {
                f(static_cast<Index>(omp_get_thread_num()),
                  static_cast<Index>(omp_get_num_threads()));
            });
        }
        error.rethrow();
        return;
    }
#endif
    f(Index{0}, Index{1});
}

} // namespace tangle::parallel
