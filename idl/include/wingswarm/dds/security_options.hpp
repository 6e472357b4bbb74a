#pragma once
// The command-line options of DDS Security, the same in every wingswarm program (CLI11).

#include <CLI/CLI.hpp>

#include <string>

#include "wingswarm/dds/security.hpp"

namespace wingswarm::dds {

/// Adds --secure DIR and --identity NAME; `default_identity` names what --identity defaults to.
inline void add_security_options(CLI::App& app, SecuritySettings* security,
                                 const std::string& default_identity) {
  app.add_option("--secure", security->dir,
                 "DDS Security: the folder made by scripts/swarm_pki.sh (default: off)")
      ->check(CLI::ExistingDirectory);
  app.add_option("--identity", security->identity,
                 "with --secure: the identity to use (default: " + default_identity + ")");
}

}  // namespace wingswarm::dds
