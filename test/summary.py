#!/usr/bin/env python3
"""scripts/test's summary: the test cases of every JUnit XML in RESULTS/gtest, the checks
of RESULTS/checks.tsv, each tier's time (RESULTS/tiers.tsv) and the ten slowest test
files (RESULTS/times.tsv).

  summary.py RESULTS EXPECTED_SKIPS

The last line is "N passed, N failed" (test cases), the line before it the checks.
Exits 1 if any case or check failed.
"""
import glob
import os
import sys
import xml.etree.ElementTree as ET


def read_tsv(path):
    if not os.path.exists(path):
        return []
    return [line.rstrip('\n').split('\t') for line in open(path) if line.strip()]


def minutes(s):
    return '%d:%04.1f' % (int(s // 60), s % 60)


def main():
    results, expected_file = sys.argv[1], sys.argv[2]
    expected = {}
    for line in open(expected_file):
        if line.strip() and not line.startswith('#'):
            suite, case, why = (line.rstrip('\n').split('\t') + ['', ''])[:3]
            expected[(suite, case)] = why
    passed = failed = skipped = 0
    for path in sorted(glob.glob(os.path.join(results, 'gtest', '*.xml'))):
        suite = os.path.basename(path)[:-4]
        p = f = s = 0
        for case in ET.parse(path).getroot().iter('testcase'):
            name = '%s.%s' % (case.get('classname'), case.get('name'))
            if case.find('failure') is not None or case.find('error') is not None:
                f += 1
                print('  FAIL %s' % name)
            elif case.find('skipped') is not None or case.get('result') == 'skipped':
                if (suite, name) in expected:
                    s += 1
                    print('  skip %s (expected: %s)' % (name, expected[(suite, name)]))
                else:
                    f += 1
                    print('  FAIL %s: skipped, and test/expected_skips.tsv does not list it' % name)
            else:
                p += 1
        print('  %-40s %3d passed, %d failed%s' % (suite, p, f, ', %d skipped' % s if s else ''))
        passed, failed, skipped = passed + p, failed + f, skipped + s

    tiers = [(row[0], float(row[1])) for row in read_tsv(os.path.join(results, 'tiers.tsv')) if len(row) >= 2]
    if tiers:
        print('\ntime per tier (m:s)')
        for name, secs in tiers:
            print('  %-12s %8s' % (name, minutes(secs)))
        print('  %-12s %8s' % ('all', minutes(sum(s for _, s in tiers))))
    times = [(row[0], row[1], float(row[2])) for row in read_tsv(os.path.join(results, 'times.tsv')) if len(row) >= 3]
    if times:
        print('the ten slowest test files (m:s)')
        for tier, name, secs in sorted(times, key=lambda t: -t[2])[:10]:
            print('  %8s  %-8s %s' % (minutes(secs), tier, name))
        print()

    checks_passed = checks_failed = 0
    for row in read_tsv(os.path.join(results, 'checks.tsv')):
        if row[1] == 'PASS':
            checks_passed += 1
        else:
            checks_failed += 1
            print('  FAIL check: %s' % row[0])
    print('checks (build, hygiene, test runs, fuzzing): %d passed, %d failed' % (checks_passed, checks_failed))
    # The last line counts test cases only.
    print('%d passed, %d failed' % (passed, failed) + (', %d skipped (expected)' % skipped if skipped else '') +
          ('; and %d check(s) failed' % checks_failed if checks_failed else ''))
    sys.exit(1 if failed or checks_failed else 0)


if __name__ == '__main__':
    main()
