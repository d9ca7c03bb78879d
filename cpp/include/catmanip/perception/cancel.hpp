// SPDX-License-Identifier: BSD-3-Clause
/// \file cancel.hpp
/// \brief Stopping a long computation from outside (a Ctrl-C in the Python binding).
#pragma once

#include <exception>
#include <functional>

namespace catmanip::perception {

/// \brief A check that long computations call from their own thread now and then (between blocks of a
/// few thousand items, a few milliseconds of work apart). Returning true stops the computation, which
/// throws Cancelled. An empty function never stops anything.
using CancelCheck = std::function<bool()>;

/// \brief Thrown by a computation whose CancelCheck returned true; it leaves no partial result.
class Cancelled : public std::exception {
 public:
  const char* what() const noexcept override { return "catmanip: the computation was cancelled"; }
};

/// \brief Calls `cancel` (when set) and throws Cancelled if it returns true.
inline void check_cancel(const CancelCheck& cancel) {
  if (cancel && cancel()) throw Cancelled();
}

/// \brief Calls check_cancel() once every `every` calls of tick().
class CancelPoll {
 public:
  CancelPoll(const CancelCheck& cancel, long every) : cancel_(cancel), every_(every < 1 ? 1 : every) {}
  void tick() {
    if (++count_ >= every_) {
      count_ = 0;
      check_cancel(cancel_);
    }
  }

 private:
  const CancelCheck& cancel_;
  long every_;
  long count_ = 0;
};

}  // namespace catmanip::perception
