# The engine, in the order data flows (each library uses only those before it):
#   kinds   the table of robot, controller and model kinds (parameters, factories, metrics)
#   spec    study specs: parsing, the schema, expansion into a plan of typed trials
#   run     trials, recorder, single writer, run directory, the scheduler (RunStudy)
#   report  pareto fronts and reports of a run directory
#   cluster the Slurm back end: job-array and merge scripts, submission, resubmission
#   cli     the homeo command: options, progress, output formats, exit codes, bench
add_subdirectory(kinds)
add_subdirectory(spec)
add_subdirectory(run)
add_subdirectory(report)
add_subdirectory(cluster)
add_subdirectory(cli)
