#include "scanimate/tracking/bvh.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "scanimate/core/error.h"

namespace scanimate::tracking {
namespace fs = std::filesystem;
namespace {

constexpr std::string_view kChannelNames[] = {"Xposition", "Yposition", "Zposition",
                                              "Xrotation", "Yrotation", "Zrotation"};

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

bool IsPosition(BvhChannel c) { return static_cast<int>(c) < 3; }
int Axis(BvhChannel c) { return static_cast<int>(c) % 3; }

// Line-aware tokenizer over the whole file.
class Parser {
 public:
  Parser(const fs::path& path, const std::string& text) : path_(path) {
    std::size_t start = 0;
    while (start <= text.size()) {
      std::size_t end = text.find('\n', start);
      if (end == std::string::npos) end = text.size();
      lines_.emplace_back(text.data() + start, end - start);
      start = end + 1;
    }
  }

  [[noreturn]] void Fail(int line, const std::string& what) const {
    throw InputError(path_.string() + ":" + std::to_string(line) + ": " + what);
  }
  // Line number (1-based) of the last line that is not blank, for errors at
  // the end of the file.
  int LastLine() const {
    for (std::size_t l = lines_.size(); l > 0; --l) {
      for (char c : lines_[l - 1]) {
        if (!IsSpace(c)) return static_cast<int>(l);
      }
    }
    return 1;
  }

  // The next token, or false at end of file. `line` is its 1-based line.
  bool Next(std::string_view* token, int* line) {
    while (line_ < lines_.size()) {
      const std::string_view l = lines_[line_];
      while (pos_ < l.size() && IsSpace(l[pos_])) ++pos_;
      if (pos_ < l.size()) {
        const std::size_t begin = pos_;
        while (pos_ < l.size() && !IsSpace(l[pos_])) ++pos_;
        *token = l.substr(begin, pos_ - begin);
        *line = static_cast<int>(line_) + 1;
        return true;
      }
      ++line_;
      pos_ = 0;
    }
    return false;
  }

  std::string_view Expect(std::string_view what) {
    std::string_view token;
    int line;
    if (!Next(&token, &line))
      Fail(LastLine(),
           "unexpected end of file: expected '" + std::string(what) + "' (truncated file?)");
    if (token != what)
      Fail(line, "expected '" + std::string(what) + "', got '" + std::string(token) + "'");
    return token;
  }

  // Any token; fails at end of file naming what was expected.
  std::string_view Require(const std::string& what, int* line) {
    std::string_view token;
    if (!Next(&token, line))
      Fail(LastLine(), "unexpected end of file: expected " + what + " (truncated file?)");
    return token;
  }

  double Number(const std::string& what) {
    int line;
    const std::string_view token = Require(what, &line);
    double value;
    if (!ParseNumber(token, &value))
      Fail(line, "expected " + what + ", got '" + std::string(token) + "'");
    return value;
  }

  // The rest of the current line, trimmed; moves to the next line.
  std::string RestOfLine(int* line) {
    *line = static_cast<int>(line_) + 1;
    std::string_view rest;
    if (line_ < lines_.size()) rest = lines_[line_].substr(std::min(pos_, lines_[line_].size()));
    while (!rest.empty() && IsSpace(rest.front())) rest.remove_prefix(1);
    while (!rest.empty() && IsSpace(rest.back())) rest.remove_suffix(1);
    ++line_;
    pos_ = 0;
    return std::string(rest);
  }

  // The remaining lines after the current one's consumed part, as line
  // numbers and views (used for the frame block).
  std::size_t line_index() const { return line_; }
  const std::vector<std::string_view>& lines() const { return lines_; }
  std::size_t pos() const { return pos_; }

  static bool ParseNumber(std::string_view token, double* value) {
    if (!token.empty() && token.front() == '+') token.remove_prefix(1);
    const char* end = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(token.data(), end, *value);
    return ec == std::errc() && ptr == end && std::isfinite(*value);
  }

 private:
  const fs::path& path_;
  std::vector<std::string_view> lines_;
  std::size_t line_ = 0;
  std::size_t pos_ = 0;
};

void ParseJoint(Parser& parser, int parent, BvhMotion* motion, int* num_channels) {
  int name_line;
  std::string name = parser.RestOfLine(&name_line);
  if (name.empty()) parser.Fail(name_line, "expected a joint name");
  const int index = static_cast<int>(motion->joints.size());
  motion->joints.emplace_back();
  motion->joints[index].name = std::move(name);
  motion->joints[index].parent = parent;
  parser.Expect("{");
  bool has_offset = false;
  bool has_channels = false;
  while (true) {
    int line;
    const std::string_view token = parser.Require("'}'", &line);
    if (token == "}") break;
    if (token == "OFFSET") {
      if (has_offset)
        parser.Fail(line, "second OFFSET in joint '" + motion->joints[index].name + "'");
      has_offset = true;
      for (int k = 0; k < 3; ++k)
        motion->joints[index].offset[k] = parser.Number("an OFFSET number");
    } else if (token == "CHANNELS") {
      if (has_channels)
        parser.Fail(line, "second CHANNELS in joint '" + motion->joints[index].name + "'");
      has_channels = true;
      int count_line;
      const std::string_view count_token = parser.Require("a channel count", &count_line);
      int count = -1;
      const auto [ptr, ec] =
          std::from_chars(count_token.data(), count_token.data() + count_token.size(), count);
      if (ec != std::errc() || ptr != count_token.data() + count_token.size() || count < 0 ||
          count > 6) {
        parser.Fail(count_line,
                    "channel count must be 0..6, got '" + std::string(count_token) + "'");
      }
      BvhJoint& joint = motion->joints[index];
      joint.first_channel = *num_channels;
      for (int c = 0; c < count; ++c) {
        int channel_line;
        const std::string_view channel = parser.Require("a channel name", &channel_line);
        const auto* found = std::find(std::begin(kChannelNames), std::end(kChannelNames), channel);
        if (found == std::end(kChannelNames)) {
          parser.Fail(channel_line, "unknown channel '" + std::string(channel) +
                                        "' (expected Xposition .. Zrotation)");
        }
        const auto value = static_cast<BvhChannel>(found - std::begin(kChannelNames));
        if (std::find(joint.channels.begin(), joint.channels.end(), value) != joint.channels.end())
          parser.Fail(channel_line, "channel '" + std::string(channel) + "' listed twice");
        joint.channels.push_back(value);
      }
      *num_channels += count;
    } else if (token == "JOINT") {
      ParseJoint(parser, index, motion, num_channels);
    } else if (token == "End") {
      parser.Expect("Site");
      if (motion->joints[index].has_end_site)
        parser.Fail(line, "second End Site in joint '" + motion->joints[index].name + "'");
      parser.Expect("{");
      parser.Expect("OFFSET");
      Eigen::Vector3d end;
      for (int k = 0; k < 3; ++k) end[k] = parser.Number("an OFFSET number");
      parser.Expect("}");
      motion->joints[index].has_end_site = true;
      motion->joints[index].end_offset = end;
    } else {
      parser.Fail(line, "unexpected '" + std::string(token) +
                            "' (expected OFFSET, CHANNELS, JOINT, End Site or '}')");
    }
  }
  if (!has_offset)
    parser.Fail(name_line, "joint '" + motion->joints[index].name + "' has no OFFSET");
  if (!has_channels) motion->joints[index].first_channel = *num_channels;
}

Eigen::Matrix3d AxisRotation(int axis, double degrees) {
  return Eigen::AngleAxisd(degrees * std::numbers::pi / 180.0, Eigen::Vector3d::Unit(axis))
      .toRotationMatrix();
}

void AppendNumber(double value, std::string* out) {
  char buffer[64];
  const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
  if (ec != std::errc()) throw std::logic_error("bvh: cannot format a number");
  out->append(buffer, ptr);
}

void WriteFileAtomically(const fs::path& path, const std::string& bytes) {
  static std::atomic<int> counter{0};
  fs::path temporary = path;
  temporary += ".tmp-" + std::to_string(getpid()) + "-" + std::to_string(counter++);
  auto fail = [&](const std::string& what) { throw InputError(path.string() + ": " + what); };
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) fail("cannot create temporary file: " + std::string(std::strerror(errno)));
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      ::close(fd);
      ::unlink(temporary.c_str());
      fail("write error: " + std::string(std::strerror(error)));
    }
    written += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    fail("write error: " + std::string(std::strerror(error)));
  }
  std::error_code ec;
  fs::rename(temporary, path, ec);
  if (ec) {
    ::unlink(temporary.c_str());
    fail("cannot rename the temporary file into place: " + ec.message());
  }
}

void WriteJoint(const BvhMotion& motion, const std::vector<std::vector<int>>& children, int j,
                int depth, std::string* out) {
  const BvhJoint& joint = motion.joints[j];
  const std::string indent(depth, '\t');
  out->append(indent).append(joint.parent < 0 ? "ROOT " : "JOINT ").append(joint.name).append("\n");
  out->append(indent).append("{\n");
  out->append(indent).append("\tOFFSET");
  for (int k = 0; k < 3; ++k) {
    out->push_back(' ');
    AppendNumber(joint.offset[k], out);
  }
  out->append("\n");
  out->append(indent).append("\tCHANNELS ").append(std::to_string(joint.channels.size()));
  for (BvhChannel c : joint.channels) out->append(" ").append(BvhChannelName(c));
  out->append("\n");
  for (int child : children[j]) WriteJoint(motion, children, child, depth + 1, out);
  if (joint.has_end_site) {
    out->append(indent).append("\tEnd Site\n");
    out->append(indent).append("\t{\n");
    out->append(indent).append("\t\tOFFSET");
    for (int k = 0; k < 3; ++k) {
      out->push_back(' ');
      AppendNumber(joint.end_offset[k], out);
    }
    out->append("\n");
    out->append(indent).append("\t}\n");
  }
  out->append(indent).append("}\n");
}

}  // namespace

std::string_view BvhChannelName(BvhChannel channel) {
  return kChannelNames[static_cast<int>(channel)];
}

int BvhMotion::NumChannels() const {
  int n = 0;
  for (const BvhJoint& joint : joints) n += static_cast<int>(joint.channels.size());
  return n;
}

int BvhMotion::NumEndSites() const {
  int n = 0;
  for (const BvhJoint& joint : joints) n += joint.has_end_site ? 1 : 0;
  return n;
}

int BvhMotion::FindJoint(std::string_view name) const {
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].name == name) return static_cast<int>(j);
  }
  return -1;
}

int BvhMotion::EndSiteIndex(int joint) const {
  if (joint < 0 || joint >= static_cast<int>(joints.size()) || !joints[joint].has_end_site)
    return -1;
  int rank = 0;
  for (int j = 0; j < joint; ++j) rank += joints[j].has_end_site ? 1 : 0;
  return static_cast<int>(joints.size()) + rank;
}

BvhMotion ReadBvh(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open BVH file");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string text = buffer.str();
  Parser parser(path, text);

  BvhMotion motion;
  parser.Expect("HIERARCHY");
  parser.Expect("ROOT");
  int num_channels = 0;
  ParseJoint(parser, -1, &motion, &num_channels);
  {
    int line;
    const std::string_view token = parser.Require("'MOTION'", &line);
    if (token == "ROOT") parser.Fail(line, "more than one ROOT is not supported");
    if (token != "MOTION") parser.Fail(line, "expected 'MOTION', got '" + std::string(token) + "'");
  }
  parser.Expect("Frames:");
  int frames_line;
  const std::string_view count_token = parser.Require("the frame count", &frames_line);
  long num_frames = -1;
  {
    const auto [ptr, ec] =
        std::from_chars(count_token.data(), count_token.data() + count_token.size(), num_frames);
    if (ec != std::errc() || ptr != count_token.data() + count_token.size() || num_frames < 0)
      parser.Fail(frames_line, "expected a frame count, got '" + std::string(count_token) + "'");
    // Each frame needs a line of its own: a count far beyond the lines left
    // (not just a cut-off file, reported at its end below) is refused before
    // the frame block is allocated for it.
    const long lines_left = static_cast<long>(parser.lines().size() - parser.line_index());
    if (num_frames > 2 * lines_left + 1000) {
      parser.Fail(frames_line, "'Frames: " + std::string(count_token) + "' but the file has only " +
                                   std::to_string(lines_left) + " lines left (truncated file?)");
    }
  }
  parser.Expect("Frame");
  parser.Expect("Time:");
  int time_line;
  {
    const std::string_view token = parser.Require("the frame time", &time_line);
    double value;
    if (!Parser::ParseNumber(token, &value) || !(value > 0.0))
      parser.Fail(time_line, "expected a positive frame time, got '" + std::string(token) + "'");
    motion.frame_time = value;
  }
  {
    int line;
    const std::string rest = parser.RestOfLine(&line);
    if (!rest.empty()) parser.Fail(line, "unexpected '" + rest + "' after the frame time");
  }

  // Frame block: one line per frame, exactly num_channels numbers.
  motion.frames.resize(num_frames, num_channels);
  const auto& lines = parser.lines();
  long frame = 0;
  for (std::size_t l = parser.line_index(); l < lines.size(); ++l) {
    const int line = static_cast<int>(l) + 1;
    std::string_view rest = lines[l];
    int count = 0;
    while (true) {
      while (!rest.empty() && IsSpace(rest.front())) rest.remove_prefix(1);
      if (rest.empty()) break;
      std::size_t end = 0;
      while (end < rest.size() && !IsSpace(rest[end])) ++end;
      const std::string_view token = rest.substr(0, end);
      rest.remove_prefix(end);
      if (frame >= num_frames)
        parser.Fail(line, "more frame lines than 'Frames: " + std::to_string(num_frames) + "'");
      if (count >= num_channels) {
        parser.Fail(line, "frame " + std::to_string(frame) + " has more than the " +
                              std::to_string(num_channels) +
                              " numbers of the hierarchy's channels");
      }
      double value;
      if (!Parser::ParseNumber(token, &value))
        parser.Fail(line, "expected a number, got '" + std::string(token) + "'");
      motion.frames(frame, count++) = value;
    }
    if (count == 0) continue;  // blank line
    if (count != num_channels) {
      parser.Fail(line, "frame " + std::to_string(frame) + " has " + std::to_string(count) +
                            " numbers, expected " + std::to_string(num_channels) +
                            " (truncated file?)");
    }
    ++frame;
  }
  if (frame < num_frames) {
    parser.Fail(parser.LastLine(),
                "unexpected end of file: 'Frames: " + std::to_string(num_frames) + "' but only " +
                    std::to_string(frame) + " frame lines (truncated file?)");
  }
  return motion;
}

void WriteBvh(const fs::path& path, const BvhMotion& motion) {
  if (motion.joints.empty()) throw std::invalid_argument("WriteBvh: no joints");
  std::vector<std::vector<int>> children(motion.joints.size());
  int channel = 0;
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    const BvhJoint& joint = motion.joints[j];
    if ((j == 0) != (joint.parent < 0) || joint.parent >= static_cast<int>(j))
      throw std::invalid_argument("WriteBvh: joint '" + joint.name + "': bad parent order");
    if (joint.first_channel != channel && !joint.channels.empty())
      throw std::invalid_argument("WriteBvh: joint '" + joint.name + "': channels not in order");
    channel += static_cast<int>(joint.channels.size());
    if (joint.parent >= 0) children[joint.parent].push_back(static_cast<int>(j));
  }
  if (motion.frames.cols() != channel && motion.frames.rows() > 0)
    throw std::invalid_argument("WriteBvh: frames have " + std::to_string(motion.frames.cols()) +
                                " columns for " + std::to_string(channel) + " channels");
  // Writing children in index order must visit the joints in index order.
  {
    std::vector<int> order;
    std::vector<int> stack = {0};
    while (!stack.empty()) {
      const int j = stack.back();
      stack.pop_back();
      order.push_back(j);
      for (auto it = children[j].rbegin(); it != children[j].rend(); ++it) stack.push_back(*it);
    }
    for (std::size_t k = 0; k < order.size(); ++k) {
      if (order[k] != static_cast<int>(k))
        throw std::invalid_argument("WriteBvh: joints are not in depth-first order");
    }
  }
  if (!(motion.frame_time > 0.0) || !std::isfinite(motion.frame_time))
    throw std::invalid_argument("WriteBvh: frame time must be > 0");
  if (!motion.frames.allFinite())
    throw std::invalid_argument("WriteBvh: non-finite channel values");
  for (const BvhJoint& joint : motion.joints) {
    if (!joint.offset.allFinite() || !joint.end_offset.allFinite())
      throw std::invalid_argument("WriteBvh: joint '" + joint.name + "': non-finite offset");
  }

  std::string out = "HIERARCHY\n";
  WriteJoint(motion, children, 0, 0, &out);
  out += "MOTION\nFrames: " + std::to_string(motion.frames.rows()) + "\nFrame Time: ";
  AppendNumber(motion.frame_time, &out);
  out += "\n";
  for (Eigen::Index f = 0; f < motion.frames.rows(); ++f) {
    for (Eigen::Index c = 0; c < motion.frames.cols(); ++c) {
      if (c > 0) out.push_back(' ');
      AppendNumber(motion.frames(f, c), &out);
    }
    out.push_back('\n');
  }
  WriteFileAtomically(path, out);
}

std::vector<Eigen::Isometry3d> BvhWorldFromJoint(const BvhMotion& motion, int frame) {
  if (frame < -1 || frame >= motion.NumFrames())
    throw std::out_of_range("BvhWorldFromJoint: frame " + std::to_string(frame));
  std::vector<Eigen::Isometry3d> world(motion.joints.size());
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    const BvhJoint& joint = motion.joints[j];
    Eigen::Vector3d translation = joint.offset;
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
    if (frame >= 0) {
      for (std::size_t c = 0; c < joint.channels.size(); ++c) {
        const double value = motion.frames(frame, joint.first_channel + static_cast<int>(c));
        if (IsPosition(joint.channels[c])) {
          translation[Axis(joint.channels[c])] += value;
        } else {
          rotation = rotation * AxisRotation(Axis(joint.channels[c]), value);
        }
      }
    }
    Eigen::Isometry3d parent_from_joint = Eigen::Isometry3d::Identity();
    parent_from_joint.linear() = rotation;
    parent_from_joint.translation() = translation;
    world[j] = joint.parent < 0 ? parent_from_joint : world[joint.parent] * parent_from_joint;
  }
  return world;
}

std::vector<Eigen::Vector3d> BvhJointPositions(const BvhMotion& motion, int frame) {
  const std::vector<Eigen::Isometry3d> world = BvhWorldFromJoint(motion, frame);
  std::vector<Eigen::Vector3d> positions;
  positions.reserve(motion.joints.size() + motion.NumEndSites());
  for (const auto& transform : world) positions.push_back(transform.translation());
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    if (motion.joints[j].has_end_site) positions.push_back(world[j] * motion.joints[j].end_offset);
  }
  return positions;
}

std::vector<Eigen::Vector3d> BvhRestPositions(const BvhMotion& motion) {
  return BvhJointPositions(motion, -1);
}

namespace {

// Point indices (into BvhJointPositions) of the head joint, its descendants
// and their end sites; empty when no joint is named *head*.
std::vector<int> HeadPoints(const BvhMotion& motion) {
  int head = -1;
  for (const char* name : {"head", "neck"}) {
    for (std::size_t j = 0; j < motion.joints.size() && head < 0; ++j) {
      if (Lower(motion.joints[j].name).find(name) != std::string::npos) head = static_cast<int>(j);
    }
  }
  std::vector<int> points;
  if (head < 0) return points;
  std::vector<bool> below(motion.joints.size(), false);
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    const int parent = motion.joints[j].parent;
    below[j] = static_cast<int>(j) == head || (parent >= 0 && below[parent]);
    if (below[j]) {
      points.push_back(static_cast<int>(j));
      if (motion.joints[j].has_end_site) points.push_back(motion.EndSiteIndex(static_cast<int>(j)));
    }
  }
  return points;
}

std::vector<int> FootPoints(const BvhMotion& motion) {
  std::vector<int> points;
  for (std::size_t j = 0; j < motion.joints.size(); ++j) {
    const std::string name = Lower(motion.joints[j].name);
    if (name.find("foot") != std::string::npos || name.find("toe") != std::string::npos ||
        name.find("ankle") != std::string::npos) {
      points.push_back(static_cast<int>(j));
      if (motion.joints[j].has_end_site) points.push_back(motion.EndSiteIndex(static_cast<int>(j)));
    }
  }
  return points;
}

}  // namespace

Eigen::Vector3d BvhUpAxis(const BvhMotion& motion) {
  const std::vector<int> head = HeadPoints(motion);
  const std::vector<int> feet = FootPoints(motion);
  if (head.empty() || feet.empty()) return Eigen::Vector3d::UnitY();
  const std::vector<Eigen::Vector3d> rest = BvhRestPositions(motion);
  Eigen::Vector3d foot_centre = Eigen::Vector3d::Zero();
  for (int p : feet) foot_centre += rest[p];
  foot_centre /= static_cast<double>(feet.size());
  const Eigen::Vector3d direction = rest[head.front()] - foot_centre;
  if (direction.norm() == 0.0) return Eigen::Vector3d::UnitY();
  Eigen::Index axis;
  direction.cwiseAbs().maxCoeff(&axis);
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  up[axis] = direction[axis] > 0 ? 1.0 : -1.0;
  return up;
}

double BvhStandingHeight(const BvhMotion& motion) {
  const std::vector<Eigen::Vector3d> rest = BvhRestPositions(motion);
  const Eigen::Vector3d up = BvhUpAxis(motion);
  std::vector<int> head = HeadPoints(motion);
  double lowest = std::numeric_limits<double>::infinity();
  double highest = -std::numeric_limits<double>::infinity();
  for (const auto& p : rest) lowest = std::min(lowest, p.dot(up));
  if (head.empty()) {
    for (const auto& p : rest) highest = std::max(highest, p.dot(up));
  } else {
    for (int p : head) highest = std::max(highest, rest[p].dot(up));
  }
  const double height = highest - lowest;
  if (!(height > 0.0)) throw InputError("BVH skeleton has no standing height (a flat rest pose)");
  return height;
}

}  // namespace scanimate::tracking
