#!/usr/bin/env python3
"""Checks that every node's reference page lists exactly the parameters the node reads.

Usage: check_node_params.py [REPO_ROOT]   (exit 0: they agree; 1: a mismatch, each printed)

What counts as "read": in every .cpp/.h under src/ and include/, a call of
  readParam(<handle>, NAME, ...)        (include/servosila_engineer/ros/params.h)
  readList(<handle>, NAME, ...)         (src/ros/teleop_bridge_params.cpp: ~topics, ~locks)
  <handle>.param(NAME ...), <handle>.param<T>(NAME ...), getParam(NAME ...),
  hasParam(NAME ...), searchParam(NAME ...), getParamCached(NAME ...),
  ros::param::get(NAME ...), ros::param::getCached(NAME ...)
NAME is evaluated: string literals and std::string("...") are taken as they are, a
local std::string variable defined in the same file is expanded, and any other piece
(a call such as teleop::jointName(...)) becomes a placeholder. A name that is only a
helper's own argument (readParam's `name`) is in FORWARDED below; any other name the
script cannot evaluate is an error, so a new kind of read cannot slip by.

What counts as "listed": every table row in the page's "## Parameters" section (up to
the next "## " heading) whose first cell starts with a `code` name; a leading ~ (private)
is dropped before comparing, since the check compares names, not namespaces. One
parameter per row.

Families: a placeholder in angle brackets stands for any value of one path part, and
all placeholders compare equal: the code's "joints/" + jointName(j) + "/count_min" is
the page's `~joints/<joint>/count_min`. A parameter that is a map or a list (camera's
~controls, the bridge's ~topics and ~locks) is one row under its own name; its keys or
entries are described in the row, not checked.

Not checked: parameters that a library reads for the node (dynamic_reconfigure's
configs, image_transport's) go in a section of their own, outside "## Parameters".
The one exception, ~diagnostic_period, read by diagnostic_updater, may be listed on
the page of any node whose sources construct a diagnostic_updater::Updater.

Which page a source file belongs to: SOURCE_PAGES below, by hand. A file that reads a
parameter and is in no entry is an error (a new node needs its page).
"""
import os
import re
import sys

SOURCE_PAGES = {
    "src/ros/teleop_bridge.cpp": "teleop_bridge",
    "src/ros/teleop_bridge_params.cpp": "teleop_bridge",
    "src/ros/camera_driver.cpp": "camera",
    "src/ros/stereo_nodelets.cpp": "stereo",
    "src/ros/image_stats_nodelet.cpp": "image_stats",
    "src/nodes/square_drive_node.cpp": "square_drive",
    "src/ros/gamepad_teleop.cpp": "gamepad_teleop",
    "src/gui/teleop_gui_main.cpp": "teleop_gui",
    "src/gui/ros_link.cpp": "teleop_gui",
    "src/ros/video_streamer.cpp": "video_streamer",
    "src/ros/stream_client.cpp": "stream_client",
    "src/ros/sim_camera.cpp": "sim_camera",
    "src/ros/grasp_estimator.cpp": "grasp_estimator",
    "src/ros/grasp_executor.cpp": "grasp_executor",
    "src/nodes/grasp_demo_node.cpp": "grasp_demo",
}
# Pages of programs that read no ROS parameter (their options are command-line ones);
# their "## Parameters" section, if any, must stay empty of rows.
PAGES_WITHOUT_PARAMS = {"mock_robot"}

# (file, name expression): reads whose name is a helper's argument, or another node's
# parameter, with the reason.
FORWARDED = {
    ("include/servosila_engineer/ros/params.h", "name"): "readParam's own argument",
    ("src/ros/teleop_bridge_params.cpp", "list"): "readList's own argument",
    ("src/gui/ros_link.cpp", "heartbeatParameter(topics_)"):
        "teleop_bridge's ~e_stop_heartbeat_timeout, on the bridge's page",
}

LIBRARY_PARAMS = {"diagnostic_period": "diagnostic_updater::Updater"}

CALL = re.compile(
    r"\b(?:readParam|readList)\s*\(|"
    r"(?:\.|->)(?:param|getParam|hasParam|searchParam|getParamCached)\s*(?:<[^<>()]*>)?\s*\(|"
    r"\bros::param::(?:param|get|getCached|has|search)\s*(?:<[^<>()]*>)?\s*\(")
STRING = re.compile(r'"((?:[^"\\]|\\.)*)"')
CHAR = re.compile(r"'(?:\\.|[^\\'])'")


def strip_comments(text):
    """Blanks // and /* */ comments, keeping strings, line numbers and offsets."""
    out, i, n = [], 0, len(text)
    while i < n:
        c = text[i]
        if c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(text[i:j + 1])
            i = j + 1
        elif c == "'" and CHAR.match(text, i):
            j = CHAR.match(text, i).end()  # a character literal such as '"': not a string
            out.append(" " * (j - i))
            i = j
        elif text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def split_args(text, start):
    """The top-level, comma-separated arguments of the call whose '(' is at start - 1."""
    args, depth, cur, i = [], 0, [], start
    while i < len(text):
        c = text[i]
        if c == '"':
            m = STRING.match(text, i)
            cur.append(m.group(0))
            i = m.end()
            continue
        if c in "([{":
            depth += 1
        elif c in ")]}":
            if depth == 0:
                args.append("".join(cur).strip())
                return args
            depth -= 1
        elif c == "," and depth == 0:
            args.append("".join(cur).strip())
            cur = []
            i += 1
            continue
        cur.append(c)
        i += 1
    return args


def split_plus(expr):
    parts, depth, cur, i = [], 0, [], 0
    while i < len(expr):
        c = expr[i]
        if c == '"':
            m = STRING.match(expr, i)
            cur.append(m.group(0))
            i = m.end()
            continue
        if c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
        elif c == "+" and depth == 0:
            parts.append("".join(cur).strip())
            cur = []
            i += 1
            continue
        cur.append(c)
        i += 1
    parts.append("".join(cur).strip())
    return parts


def evaluate(expr, text, pos, depth=0):
    """The parameter name expr stands for, with <> for what is not known, or None."""
    out = []
    for piece in split_plus(expr):
        m = re.fullmatch(r'(?:std::string\s*\(\s*)?"((?:[^"\\]|\\.)*)"\s*\)?', piece)
        if m:
            out.append(m.group(1))
            continue
        if re.fullmatch(r"[A-Za-z_]\w*", piece):
            defs = [d for d in re.finditer(r"\bstd::string\s+" + piece + r"\s*=\s*([^;]+);", text)
                    if d.start() < pos]
            if not defs or depth > 5:
                return None
            value = evaluate(defs[-1].group(1), text, defs[-1].start(), depth + 1)
            if value is None:
                return None
            out.append(value)
            continue
        if re.fullmatch(r"[\w:]+\s*\(.*\)", piece, re.S):
            out.append("<>")
            continue
        return None
    return "".join(out)


def normalise(name):
    name = name.strip().lstrip("~")
    return re.sub(r"<[^<>/]*>", "<>", name)


def shown(name):
    return name.replace("<>", "<name>")


def code_reads(root):
    """{page: {name: (file, line)}}, and the errors."""
    reads, errors = {}, []
    for top in ("src", "include"):
        for dirpath, _, files in os.walk(os.path.join(root, top)):
            for f in sorted(files):
                if not f.endswith((".cpp", ".h")):
                    continue
                path = os.path.join(dirpath, f)
                rel = os.path.relpath(path, root)
                with open(path, encoding="utf-8") as fh:
                    text = strip_comments(fh.read())
                for m in CALL.finditer(text):
                    # A declaration or definition, not a call: readParams() and the like.
                    if re.search(r"(?:void|\w+Params)\s+[\w:]*$", text[max(0, m.start() - 40):m.start()]):
                        continue
                    args = split_args(text, m.end())
                    helper = m.group(0).startswith(("readParam", "readList"))
                    if len(args) < (2 if helper else 1):
                        continue  # not a read: no name argument
                    expr = args[1] if helper else args[0]
                    line = text.count("\n", 0, m.start()) + 1
                    if (rel, expr) in FORWARDED:
                        continue
                    if re.match(r"const\s|ros::NodeHandle|\w+\s*&", expr):
                        continue  # a signature
                    name = evaluate(expr, text, m.start())
                    if name is None:
                        errors.append("%s:%d: cannot tell which parameter `%s` names; add it to FORWARDED "
                                      "in test/docs/check_node_params.py if it is a helper's argument" %
                                      (rel, line, expr))
                        continue
                    page = SOURCE_PAGES.get(rel)
                    if page is None:
                        errors.append("%s:%d reads ~%s, but the file has no node page: add it to SOURCE_PAGES "
                                      "in test/docs/check_node_params.py" % (rel, line, shown(name)))
                        continue
                    reads.setdefault(page, {}).setdefault(normalise(name), (rel, line))
    return reads, errors


def page_params(path):
    """{name: line} of the rows of the page's "## Parameters" tables."""
    names, inside = {}, False
    with open(path, encoding="utf-8") as fh:
        for number, line in enumerate(fh, 1):
            if line.startswith("## "):
                inside = line.strip().lower().startswith("## parameters")
                continue
            if not inside or not line.lstrip().startswith("|"):
                continue
            cells = line.strip().strip("|").split("|")
            m = re.match(r"\s*`([^`]+)`", cells[0])
            if m:
                names.setdefault(normalise(m.group(1)), number)
    return names


def main():
    root = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", ".."))
    reads, errors = code_reads(root)
    updaters = set()
    for rel, page in SOURCE_PAGES.items():
        for candidate in (rel, rel.replace("src/", "include/servosila_engineer/").replace(".cpp", ".h")):
            p = os.path.join(root, candidate)
            if os.path.exists(p) and "diagnostic_updater::Updater" in open(p, encoding="utf-8").read():
                updaters.add(page)
    pages = sorted(set(SOURCE_PAGES.values()) | PAGES_WITHOUT_PARAMS)
    checked = 0
    for page in pages:
        doc = "docs/nodes/%s.md" % page
        if not os.path.exists(os.path.join(root, doc)):
            errors.append("%s: missing (the node reads %d parameters)" % (doc, len(reads.get(page, {}))))
            continue
        listed = page_params(os.path.join(root, doc))
        read = reads.get(page, {})
        for name, (rel, line) in sorted(read.items()):
            checked += 1
            if name not in listed:
                errors.append("%s: missing parameter ~%s (read in %s:%d)" % (doc, shown(name), rel, line))
        for name, line in sorted(listed.items(), key=lambda kv: kv[1]):
            if name in read:
                continue
            if name in LIBRARY_PARAMS and page in updaters:
                continue
            errors.append("%s lists ~%s, which no node reads (line %d)" % (doc, shown(name), line))
    for e in errors:
        print(e)
    print("%d parameters read by the sources of %d pages, %d mismatches" % (checked, len(pages), len(errors)))
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
