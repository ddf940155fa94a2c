# Analysis of particle states (include/magsep/analysis.h): capture, buildup, aggregates and their
# events on hand-built scenes (unit); `magsep report` end to end (tests/cli/report.sh, label cli).
ms_add_test(test_analysis SOURCES tests/unit/test_analysis.c OBJECTS ms_analysis ms_shape)
