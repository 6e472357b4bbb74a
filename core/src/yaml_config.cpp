#include "wingswarm/core/yaml_config.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

namespace wingswarm::core {

namespace {
std::string show(const YAML::Node& node) {
  if (!node.IsDefined()) return "<missing>";
  if (node.IsNull()) return "<null>";
  YAML::Emitter out;
  out << YAML::Flow << node;
  std::string s = out.c_str();
  if (s.size() > 80) s = s.substr(0, 77) + "...";
  return s;
}
}  // namespace

ConfigNode::ConfigNode(YAML::Node node, std::string origin, std::string path)
    : node_(std::move(node)), origin_(std::move(origin)), path_(std::move(path)) {}

ConfigNode ConfigNode::parse(const std::string& text, const std::string& origin) {
  try {
    return ConfigNode(YAML::Load(text), origin);
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin + ": not valid YAML: " + e.what());
  }
}

ConfigNode ConfigNode::load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open the file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse(buffer.str(), path);
}

void ConfigNode::fail(const std::string& what) const {
  throw ConfigError(origin_ + ": " + (path_.empty() ? "<root>" : path_) + ": " + what +
                    " (value: " + show(node_) + ")");
}

bool ConfigNode::has(const std::string& key) const {
  return node_.IsMap() && node_[key].IsDefined() && !node_[key].IsNull();
}

ConfigNode ConfigNode::operator[](const std::string& key) const {
  const std::string child = path_.empty() ? key : path_ + "." + key;
  if (!node_.IsMap()) fail("expected a map with key '" + key + "'");
  YAML::Node n = node_[key];
  if (!n.IsDefined() || n.IsNull()) {
    throw ConfigError(origin_ + ": " + child + ": missing key");
  }
  return ConfigNode(n, origin_, child);
}

ConfigNode ConfigNode::optional(const std::string& key) const {
  const std::string child = path_.empty() ? key : path_ + "." + key;
  if (!node_.IsMap()) return ConfigNode(YAML::Node(YAML::NodeType::Undefined), origin_, child);
  return ConfigNode(node_[key], origin_, child);
}

ConfigNode ConfigNode::at(std::size_t i) const {
  if (!node_.IsSequence() || i >= node_.size()) fail("expected a list with element " + std::to_string(i));
  return ConfigNode(node_[i], origin_, path_ + "[" + std::to_string(i) + "]");
}

std::vector<std::string> ConfigNode::keys() const {
  std::vector<std::string> out;
  if (!node_.IsMap()) return out;
  for (const auto& kv : node_) out.push_back(kv.first.as<std::string>());
  return out;
}

YAML::Node ConfigNode::value_node() const {
  if (node_.IsMap()) {
    if (!node_["value"].IsDefined()) fail("expected a value or a map with 'value' and 'source'");
    return node_["value"];
  }
  return node_;
}

std::string ConfigNode::source() const {
  if (!node_.IsMap()) return "";
  const YAML::Node s = node_["source"];
  if (!s.IsDefined()) return "";
  const std::string v = s.as<std::string>();
  static const char* kAllowed[] = {"published", "estimated", "measured", "derived"};
  if (std::find(std::begin(kAllowed), std::end(kAllowed), v) == std::end(kAllowed)) {
    ConfigNode(s, origin_, path_ + ".source")
        .fail("source must be one of published, estimated, measured, derived");
  }
  return v;
}

double ConfigNode::number() const {
  const YAML::Node v = value_node();
  if (!v.IsScalar()) fail("expected a number");
  double x = 0.0;
  try {
    x = v.as<double>();
  } catch (const YAML::Exception&) {
    fail("expected a number");
  }
  if (!std::isfinite(x)) fail("expected a finite number");
  source();  // validates the tag when present
  return x;
}

double ConfigNode::number_or(const std::string& key, double fallback) const {
  return has(key) ? number(key) : fallback;
}

double ConfigNode::number_in(const std::string& key, double lo, double hi) const {
  const ConfigNode n = (*this)[key];
  const double x = n.number();
  if (x < lo || x > hi) {
    std::ostringstream os;
    os << "must be in [" << lo << ", " << hi << "]";
    n.fail(os.str());
  }
  return x;
}

double ConfigNode::number_in_or(const std::string& key, double lo, double hi,
                                double fallback) const {
  return has(key) ? number_in(key, lo, hi) : fallback;
}

int ConfigNode::integer_in_or(const std::string& key, int lo, int hi, int fallback) const {
  if (!has(key)) return fallback;
  const ConfigNode n = (*this)[key];
  const double x = n.number();
  if (x != std::floor(x) || x < lo || x > hi) {
    n.fail("must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  return static_cast<int>(x);
}

bool ConfigNode::boolean_or(const std::string& key, bool fallback) const {
  if (!has(key)) return fallback;
  const ConfigNode n = (*this)[key];
  try {
    return n.node_.as<bool>();
  } catch (const YAML::Exception&) {
    n.fail("expected true or false");
  }
}

std::string ConfigNode::string() const {
  if (!node_.IsScalar()) fail("expected a string");
  return node_.as<std::string>();
}

std::string ConfigNode::string_or(const std::string& key, const std::string& fallback) const {
  return has(key) ? string(key) : fallback;
}

Eigen::VectorXd ConfigNode::vector(std::size_t n) const {
  const YAML::Node v = value_node();
  if (!v.IsSequence() || v.size() != n) fail("expected a list of " + std::to_string(n) + " numbers");
  Eigen::VectorXd out(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    out(static_cast<Eigen::Index>(i)) = ConfigNode(v[i], origin_, path_ + "[" + std::to_string(i) + "]").number();
  }
  source();
  return out;
}

void ConfigNode::expect_only(const std::vector<std::string>& allowed) const {
  for (const std::string& k : keys()) {
    if (std::find(allowed.begin(), allowed.end(), k) == allowed.end()) {
      optional(k).fail("unknown key '" + k + "'");
    }
  }
}

}  // namespace wingswarm::core
