// sidestep drivers: the frame-kind check of a device protocol that speaks
// classic CAN data frames with 11-bit identifiers (the Tech-IMU, the
// MTi-600's CAN output): any other kind of frame is an error value.
#pragma once

namespace sidestep::drivers {

/// E::ok for a classic data frame with a standard identifier; otherwise
/// E::not_data_frame (an error frame), E::fd_frame, E::extended_id or
/// E::remote_frame, checked in that order. `Frame` is hal::CanFrame (its
/// `error`, `fd`, `extended` and `remote` flags); `E` is the driver's
/// decode error enumeration.
template <class E, class Frame>
[[nodiscard]] constexpr E classic_data_frame(const Frame& f) noexcept {
  if (f.error) return E::not_data_frame;
  if (f.fd) return E::fd_frame;
  if (f.extended) return E::extended_id;
  if (f.remote) return E::remote_frame;
  return E::ok;
}

/// The names of the frame-kind errors classic_data_frame() returns (and of
/// E::ok), or nullptr for the driver's own errors, which its to_string
/// names.
template <class E>
[[nodiscard]] constexpr const char* frame_kind_string(E e) noexcept {
  if (e == E::ok) return "ok";
  if (e == E::not_data_frame) return "not_data_frame";
  if (e == E::fd_frame) return "fd_frame";
  if (e == E::extended_id) return "extended_id";
  if (e == E::remote_frame) return "remote_frame";
  return nullptr;
}

}  // namespace sidestep::drivers
