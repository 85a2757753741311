#!/usr/bin/python3
"""scripts/miqd_report.py in a real browser: headless Chromium driven by Selenium opens the
report from the file system, finds one element per elite, hovers the fittest and reads its
fitness and descriptor, clicks an elite with a video and waits for the video to play, and
takes a screenshot that must not be blank; then a study folder's report shows its summary
table, its figure and its runs compared.

usage: check_report.py MIQD_RUN WORK_DIR   (exit 77: Chromium, chromedriver or Selenium missing)
"""
import io
import json
import os
import shutil
import subprocess
import sys
import time

miqd_run, work = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
here = os.path.dirname(os.path.abspath(__file__))
report_script = os.path.join(here, "..", "..", "scripts", "miqd_report.py")
chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
try:
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
except ImportError:
    webdriver = None
if webdriver is None or not chromium or not driver:
    print("report_browser: needs chromium, chromium-driver and python3-selenium (scripts/install-deps.sh): skipped")
    sys.exit(77)

shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


run_flags = ["--task", "halfcheetah-2x3", "--algo", "map-elites", "--batch", "8", "--init-teams", "16",
             "--episode-length", "30", "--archive", "grid:8x8", "--threads", "1", "--iterations", "3",
             "--pictures", "none"]
for seed in (3, 4):
    subprocess.run([miqd_run, *run_flags, "--seed", str(seed), "--out", os.path.join(work, f"run{seed}")],
                   check=True, capture_output=True)
report = os.path.join(work, "report")
subprocess.run([sys.executable, report_script, os.path.join(work, "run3"), os.path.join(work, "run4"), "--out", report,
                "--videos", "3", "--size", "96x96", "--miqd-run", miqd_run], check=True, capture_output=True)
with open(os.path.join(work, "run3", "archive", "archive.json")) as f:
    occupied = json.load(f)["occupied"]

options = Options()
for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--autoplay-policy=no-user-gesture-required",
          "--window-size=1400,1000"):
    options.add_argument(a)
options.binary_location = chromium
browser = webdriver.Chrome(service=Service(driver), options=options)
try:
    browser.get("file://" + os.path.join(report, "index.html"))
    players = browser.find_elements(By.TAG_NAME, "video")
    check(len(players) == 2, f"{len(players)} video players for 2 runs")
    run_id = players[0].get_attribute("id")[len("player-"):]
    cells = browser.find_elements(By.CSS_SELECTOR, f".cell[data-run='{run_id}']")
    check(len(cells) == occupied, f"{len(cells)} elements for {occupied} elites")
    # hover the fittest elite: the info line names its cell, fitness and descriptor
    best = max(cells, key=lambda c: float(c.get_attribute("data-fitness")))
    ActionChains(browser).move_to_element(best).perform()
    info = browser.find_element(By.ID, f"info-{run_id}").text
    check(f"cell {best.get_attribute('data-cell')} " in info, f"hover shows '{info}'")
    check(f"fitness {best.get_attribute('data-fitness')}" in info, f"hover shows no fitness: '{info}'")
    check(best.get_attribute("data-descriptor") in info, f"hover shows no descriptor: '{info}'")
    # the fittest has a video (it is filmed first); clicking plays it
    check(best.get_attribute("data-video") != "", "the fittest elite has no video")
    with_video = [c for c in cells if c.get_attribute("data-video")]
    check(len(with_video) == 3, f"{len(with_video)} elites with a video, --videos 3")
    ActionChains(browser).move_to_element(with_video[-1]).click().perform()
    played = 0.0
    for _ in range(100):
        played = browser.execute_script("return arguments[0].currentTime", players[0])
        if played > 0.3:
            break
        time.sleep(0.1)
    check(played > 0.3, f"the clicked elite's video did not play (currentTime {played})")
    check(players[0].get_attribute("data-cell") == with_video[-1].get_attribute("data-cell"), "another video plays")
    check(browser.execute_script("return arguments[0].videoWidth", players[0]) == 96, "the video is not 96 wide")
    # the comparison of the two seeds, and each run's curves: polylines in the page
    lines = browser.find_elements(By.TAG_NAME, "polyline")
    check(len(lines) >= 9, f"{len(lines)} curves (3 compared + 3 per run)")
    # a screenshot that is not blank: many colours, far from uniform
    import matplotlib.image as mpimg
    import numpy as np
    shot = mpimg.imread(io.BytesIO(browser.get_screenshot_as_png()), format="png")
    colours = len(np.unique((shot[..., :3] * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    check(colours > 50 and shot[..., :3].std() > 0.05, f"the screenshot looks blank ({colours} colours)")
    # a study folder (scripts/miqd_study.py's layout): its summary table and figures, and its
    # runs compared
    study = os.path.join(work, "study")
    for seed in (3, 4):
        shutil.copytree(os.path.join(work, f"run{seed}"), os.path.join(study, "runs", "halfcheetah-2x3", "map-elites",
                                                                         f"seed-{seed}"), symlinks=True)
    with open(os.path.join(study, "study.json"), "w") as f:
        json.dump({"budget": "smoke"}, f)
    with open(os.path.join(study, "summary.md"), "w") as f:
        f.write("# Study\n\n| task | algorithm | QD-score |\n|---|---|---|\n| halfcheetah-2x3 | map-elites | 123.4 |\n")
    with open(os.path.join(study, "curves-halfcheetah-2x3.png"), "wb") as f:
        f.write(browser.get_screenshot_as_png())
    subprocess.run([sys.executable, report_script, study, "--out", os.path.join(work, "study-report"), "--videos", "0",
                    "--miqd-run", miqd_run], check=True, capture_output=True)
    browser.get("file://" + os.path.join(work, "study-report", "index.html"))
    cells = [td.text for td in browser.find_elements(By.CSS_SELECTOR, "table td")]
    check(cells == ["halfcheetah-2x3", "map-elites", "123.4"], f"the study's table reads {cells}")
    figure = browser.find_elements(By.CSS_SELECTOR, "img.figure")
    check(len(figure) == 1 and browser.execute_script("return arguments[0].naturalWidth", figure[0]) > 0,
          "the study's figure is not shown")
    check("2 runs compared" in browser.page_source, "the study's runs are not compared")
finally:
    browser.quit()
if failures:
    sys.exit(1)
print("report_browser: all checks passed")
