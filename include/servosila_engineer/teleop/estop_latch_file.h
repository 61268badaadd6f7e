// The e-stop's latched state on disk, so that it survives what the parameter server does
// not (ISO 13850: an e-stop's state survives a power loss of the controller that holds
// it): a SIGKILL of the bridge, a master restart, a `rosparam set` from anyone.
//
// The file holds one line, "engaged <reason>" or "released". Each write goes to a
// temporary file in the same folder, is fsync'ed, renamed over the file, and the folder
// is fsync'ed: after a write returns, a crash at any moment leaves the new state, never
// a mix or nothing. A file that says anything else is read as engaged (the safe side),
// with the reason saying what it held. ROS-free.
#pragma once

#include <string>

namespace servosila_engineer
{
namespace teleop
{
struct LatchState
{
  bool engaged = false;
  std::string reason;  ///< why it was engaged ("" when released)
};

class EStopLatchFile
{
public:
  explicit EStopLatchFile(std::string path) : path_(std::move(path)) {}
  const std::string& path() const { return path_; }

  /// The state on disk: released when there is no file yet (the first start). false
  /// when it cannot be read (*error says why, naming the path); *state is then engaged.
  bool read(LatchState* state, std::string* error) const;
  /// Writes the state durably (above), creating missing folders. "" on success, else
  /// why, naming the path.
  std::string write(const LatchState& state) const;

private:
  std::string path_;
};

}  // namespace teleop
}  // namespace servosila_engineer
