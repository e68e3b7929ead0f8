#pragma once
// One thread pool for the data stages (import, synth capture, augment, LMM
// capture, MANN pairs). Every index writes only its own output slot, so the
// bytes are the same whatever the thread count (DESIGN.md "Randomness").

#include <cstddef>
#include <functional>

namespace trajaug {

// Calls body(i) once for every i in [0, n) on min(threads, n) threads (the
// calling thread is one of them; threads <= 1 runs everything on it, in index
// order). Indices are handed out in ascending order from a shared counter, so
// the assignment of indices to threads varies from run to run: body(i) must
// touch only state owned by index i (or synchronised state, e.g. Progress).
//
// Errors: the first exception a body throws (the first in time) is rethrown
// on the calling thread, unchanged (type and message), after every worker has
// stopped; once one has been thrown no worker starts another index (those
// already running finish). n == 0 calls nothing.
void parallel_for(size_t n, int threads, const std::function<void(size_t)>& body);

}  // namespace trajaug
