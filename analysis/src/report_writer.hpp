#pragma once
// `wingswarm report`: analyses run folders, writes the report's data (CSV series and
// metrics.json) and runs the renderer (analysis/report/render_report.py: PNG figures by
// matplotlib, report.md and a standalone report.html).

#include <string>
#include <vector>

#include "run_analysis.hpp"
#include "run_folder_reader.hpp"

namespace wingswarm::analysis {

struct ReportOptions {
  std::string out_dir;  ///< the report folder
  std::string title = "wingswarm flight report";
  AnalysisSettings analysis;
  ReadOptions read;
  bool render = true;  ///< run the renderer (false: data only)
};

struct ReportResult {
  std::string data_file;  ///< metrics.json
  std::string markdown;   ///< report.md
  std::string html;       ///< report.html
  std::size_t runs = 0;
};

/// Run folders under `paths`: a path holding config.yaml is one; any other folder is searched
/// (sorted, three levels deep). @throws RunFolderError if a path is missing or holds none.
std::vector<std::string> expand_run_dirs(const std::vector<std::string>& paths);

/// Writes the report. @throws RunFolderError / CsvError for bad input, std::runtime_error naming
/// the renderer's exit code and its stderr if rendering fails.
ReportResult write_report(const std::vector<std::string>& run_dirs, const ReportOptions& options);

/// The interpreter and script of the renderer: env WINGSWARM_PYTHON (default /usr/bin/python3,
/// Debian's, with python3-matplotlib) and WINGSWARM_REPORT_SCRIPT (default the source tree's).
std::string renderer_python();
std::string renderer_script();

/// Writes metrics.json and the CSV series for analysed runs into `data_dir`.
void write_report_data(const std::vector<RunAnalysis>& runs,
                       const std::vector<ScenarioSummary>& scenarios, const ReportOptions& options,
                       const std::string& data_dir);

}  // namespace wingswarm::analysis
