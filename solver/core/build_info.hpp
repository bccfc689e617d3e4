#pragma once
// Which build this is: the project version, the git commit it was built from
// ("+g" and 12 hex digits) and ".dirty" when the checkout had changes, e.g.
// "0.1.0+ge24fd1426ef5". Results record it (docs/output-format.md); the
// command-line tools print it with --version. Generated at every build by
// cmake/build_info.cmake; just the version where the source is no checkout.
namespace slidewave {
const char* buildId();
}  // namespace slidewave
