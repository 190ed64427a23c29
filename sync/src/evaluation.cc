#include "scanimate/sync/evaluation.h"

#include <map>
#include <set>
#include <stdexcept>
#include <utility>

namespace scanimate::sync {

SyncScore ScoreFrameSets(const std::vector<FrameSet>& sets,
                         const std::vector<std::vector<bool>>& delivered) {
  SyncScore score;
  const int num_cameras = static_cast<int>(delivered.size());
  const std::int64_t num_frames = num_cameras ? static_cast<std::int64_t>(delivered[0].size()) : 0;
  auto was_delivered = [&](int c, std::int64_t k) {
    return c >= 0 && c < num_cameras && k >= 0 && k < num_frames && delivered[c][k];
  };
  std::int64_t delivered_frames = 0;
  for (std::int64_t k = 0; k < num_frames; ++k) {
    bool all = true;
    for (int c = 0; c < num_cameras; ++c) {
      if (delivered[c].size() != delivered[0].size())
        throw std::invalid_argument("ScoreFrameSets: delivered rows differ in length");
      delivered_frames += delivered[c][k];
      all = all && delivered[c][k];
    }
    score.complete_rig_frames += all;
  }
  std::set<std::pair<int, std::int64_t>> seen;  // (camera, frame_index) emitted
  for (const FrameSet& set : sets) {
    ++score.sets;
    std::map<std::int64_t, int> votes;
    bool double_camera = false;
    for (std::size_t c = 0; c < set.members.size(); ++c) {
      if (!set.members[c]) continue;
      if (set.members[c]->camera != static_cast<int>(c)) double_camera = true;
      ++votes[set.members[c]->stamp.frame_index];
    }
    score.double_camera_sets += double_camera;
    std::int64_t majority = -1;
    int best = 0;
    for (const auto& [k, count] : votes) {
      if (count > best) {
        best = count;
        majority = k;
      }
    }
    bool all_right = true;
    for (const auto& member : set.members) {
      if (!member) continue;
      const bool right = member->stamp.frame_index == majority;
      const bool fresh = seen.insert({member->camera, member->stamp.frame_index}).second;
      if (!right || !fresh) {
        ++score.wrong;
        all_right = false;
      }
    }
    if (set.complete) {
      score.correct_complete += all_right && !double_camera;
    } else {
      ++score.incomplete_sets;
      std::vector<int> expected;
      for (int c = 0; c < num_cameras; ++c) {
        if (!was_delivered(c, majority)) expected.push_back(c);
      }
      score.incomplete_flagged += all_right && expected == set.missing;
    }
  }
  score.unassigned = delivered_frames - static_cast<std::int64_t>(seen.size());
  return score;
}

}  // namespace scanimate::sync
