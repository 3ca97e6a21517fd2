// common/unique_fd.hpp: the descriptor is closed exactly when its owner lets it go, and only then.
#include "hapticd/common/unique_fd.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <utility>

namespace hapticd::common {
namespace {

/// Whether `fd` names an open descriptor of this process.
bool is_open(int fd) {
  return ::fcntl(fd, F_GETFD) != -1;
}

/// A fresh descriptor (the read end of a pipe; the write end closed at once).
int fresh_fd() {
  int p[2];
  EXPECT_EQ(::pipe2(p, O_CLOEXEC), 0);
  ::close(p[1]);
  return p[0];
}

TEST(UniqueFd, ClosesItsDescriptorWhenDestroyed) {
  const int fd = fresh_fd();
  {
    const UniqueFd owner(fd);
    EXPECT_TRUE(owner);
    EXPECT_EQ(owner.get(), fd);
    EXPECT_TRUE(is_open(fd));
  }
  EXPECT_FALSE(is_open(fd));
}

TEST(UniqueFd, EmptyAndNegativeHoldNothing) {
  const UniqueFd none;
  EXPECT_FALSE(none);
  EXPECT_EQ(none.get(), -1);
  const UniqueFd negative(-5);
  EXPECT_FALSE(negative);
  EXPECT_EQ(negative.get(), -1);
}

TEST(UniqueFd, ReleaseGivesItUpOpen) {
  const int fd = fresh_fd();
  {
    UniqueFd owner(fd);
    EXPECT_EQ(owner.release(), fd);
    EXPECT_FALSE(owner);
  }
  EXPECT_TRUE(is_open(fd));
  ::close(fd);
}

TEST(UniqueFd, ResetClosesTheOldOneAndHoldsTheNew) {
  const int a = fresh_fd();
  const int b = fresh_fd();
  UniqueFd owner(a);
  owner.reset(b);
  EXPECT_FALSE(is_open(a));
  EXPECT_TRUE(is_open(b));
  EXPECT_EQ(owner.get(), b);
  owner.reset(b);  // the same one again: kept open
  EXPECT_TRUE(is_open(b));
  owner.reset();
  EXPECT_FALSE(is_open(b));
  EXPECT_FALSE(owner);
}

TEST(UniqueFd, MovesTransferOwnershipAndAssignmentClosesTheTarget) {
  const int a = fresh_fd();
  const int b = fresh_fd();
  UniqueFd first(a);
  UniqueFd second(std::move(first));
  EXPECT_FALSE(first);  // NOLINT(bugprone-use-after-move): moved-from holds none, checked
  EXPECT_EQ(second.get(), a);
  UniqueFd third(b);
  third = std::move(second);
  EXPECT_FALSE(is_open(b));  // the target's own descriptor was closed
  EXPECT_TRUE(is_open(a));
  EXPECT_EQ(third.get(), a);
  UniqueFd& same = third;
  third = std::move(same);  // a self-move keeps it
  EXPECT_TRUE(is_open(a));
  EXPECT_EQ(third.get(), a);
}

}  // namespace
}  // namespace hapticd::common
