// t4t-ar's additions to viser's page (served by t4t_ar/viewer/page_assets.py). viser's React client owns the DOM;
// this script only adds attributes it leaves unset, two regions of its own, and keyboard handling, and redoes
// that whenever the client re-renders. Text from the server is only ever set with textContent.
"use strict";

(() => {
  const ICON_NAMES = {
    "tabler-icon-adjustments": "Settings and diagnostics",
    "tabler-icon-arrow-back": "Back to the controls",
    "tabler-icon-x": "Close",
  };
  const MANTINE_NAMES = {
    "mantine-CloseButton-root": "Close",
    "mantine-ColorInput-eyeDropperButton": "Pick the colour from the screen",
  };
  const STATUS_EVERY_MS = 2000; // a screen reader hears the status at most this often while frames play
  const SHORTCUTS = {
    " ": () => clickButton(["Play", "Pause"]),
    k: () => clickButton(["Play", "Pause"]),
    ",": () => clickButton(["◀ frame"]),
    ".": () => clickButton(["frame ▶"]),
    "[": () => clickButton(["◀ event"]),
    "]": () => clickButton(["event ▶"]),
    h: () => togglePanel(),
  };

  let statusRegion = null;
  let caption = null;
  let captionTimer = null;
  let lastCaption = null;
  let statusSentAt = 0;
  let statusTimer = null;

  function accessibleText(element) {
    return (element.getAttribute("aria-label") || element.textContent || "").trim();
  }

  function nameIconButtons() {
    for (const button of document.querySelectorAll("button, [role='button']")) {
      if (accessibleText(button) || button.getAttribute("aria-labelledby")) continue;
      const icon = button.querySelector("svg[class*='tabler-icon-']");
      const known = icon && Object.keys(ICON_NAMES).find((name) => icon.classList.contains(name));
      // Mantine's own buttons (a notice's close, a colour field's eyedropper) draw icons that are not tabler's.
      const mantine = Object.keys(MANTINE_NAMES).find((name) => button.classList.contains(name));
      const name = known ? ICON_NAMES[known] : mantine ? MANTINE_NAMES[mantine] : null;
      if (name) button.setAttribute("aria-label", name);
    }
  }

  // The text of the label in the viser row around element (rows nest: the outermost row holds the label).
  function rowLabel(element) {
    for (let row = element.closest(".mantine-Flex-root"); row; row = row.parentElement.closest(".mantine-Flex-root")) {
      const label = row.querySelector(":scope > div > p > label");
      if (label) return label.textContent.trim();
    }
    return "";
  }

  function nameInputs() {
    for (const slider of document.querySelectorAll("[role='slider']")) {
      const label = rowLabel(slider);
      if (slider.getAttribute("aria-label") === label) continue;
      if (label) slider.setAttribute("aria-label", label);
    }
    for (const input of document.querySelectorAll("input:not([type='hidden'])")) {
      if (input.getAttribute("aria-label") || (input.labels && input.labels.length)) continue;
      if (input.getAttribute("aria-labelledby")) continue;
      const label = rowLabel(input);
      if (label) input.setAttribute("aria-label", input.type === "text" ? label : `${label} (number)`);
    }
  }

  // viser's folder headers are clickable boxes: give them a button's role, a tab stop and Enter/Space.
  function makeFoldersButtons() {
    for (const header of document.querySelectorAll("[data-with-border='true'] > .mantine-Paper-root:first-child")) {
      const open = !!header.querySelector("svg.tabler-icon-chevron-up");
      const expandable = !!header.querySelector("svg[class*='tabler-icon-chevron']:not([style*='display: none'])");
      if (!header.dataset.t4tFolder) {
        header.dataset.t4tFolder = "1";
        header.setAttribute("role", "button");
        header.setAttribute("tabindex", "0");
        header.addEventListener("keydown", (event) => {
          if (event.key === "Enter" || event.key === " ") {
            event.preventDefault();
            event.stopPropagation();
            header.click();
          }
        });
      }
      if (expandable) header.setAttribute("aria-expanded", String(open));
      else header.removeAttribute("aria-expanded");
    }
  }

  function describeCanvas() {
    for (const canvas of document.querySelectorAll("canvas")) {
      if (canvas.getAttribute("role") === "img") continue;
      canvas.setAttribute("role", "img");
      canvas.setAttribute("aria-label", "3D view of the recording (described by the status line)");
      canvas.setAttribute("aria-describedby", "t4t-ar-status");
    }
  }

  function ensureRegions() {
    if (!statusRegion) {
      statusRegion = document.createElement("div");
      statusRegion.id = "t4t-ar-status";
      statusRegion.className = "t4t-ar-visually-hidden";
      statusRegion.setAttribute("role", "status");
      statusRegion.setAttribute("aria-live", "polite");
      statusRegion.setAttribute("aria-atomic", "true");
      statusRegion.setAttribute("aria-label", "What is on screen");
      document.body.appendChild(statusRegion);
    }
    if (!caption) {
      caption = document.createElement("div");
      caption.id = "t4t-ar-caption";
      caption.setAttribute("role", "log");
      caption.setAttribute("aria-live", "polite");
      caption.setAttribute("aria-label", "Spoken guidance");
      caption.hidden = true;
      document.body.appendChild(caption);
    }
  }

  // The status line's text, heard at most every STATUS_EVERY_MS, its newest version always last.
  function mirrorStatus() {
    const source = document.querySelector("[data-t4t-status]");
    const text = source ? source.textContent.trim() : "";
    if (!text || text === statusRegion.textContent) return;
    const wait = statusSentAt + STATUS_EVERY_MS - Date.now();
    if (wait > 0) {
      if (!statusTimer) statusTimer = setTimeout(() => { statusTimer = null; mirrorStatus(); }, wait);
      return;
    }
    statusSentAt = Date.now();
    statusRegion.textContent = text;
  }

  // The sentence being spoken, over the view, for as long as its audio lasts.
  function showCaption() {
    const source = document.querySelector("[data-t4t-caption]");
    if (!source || source.dataset.clip === lastCaption) return;
    lastCaption = source.dataset.clip;
    const text = source.dataset.t4tCaption.trim();
    const duration = Math.min(Math.max(Number(source.dataset.durationMs) || 3000, 1500), 20000);
    clearTimeout(captionTimer);
    caption.textContent = text;
    caption.hidden = !text;
    captionTimer = setTimeout(() => { caption.hidden = true; }, duration);
  }

  function shortcutsOn() {
    for (const label of document.querySelectorAll("p > label")) {
      if (label.textContent.trim() !== "Keyboard shortcuts") continue;
      const box = label.closest(".mantine-Flex-root").querySelector("input[type='checkbox']");
      return !box || box.checked;
    }
    return true;
  }

  function clickButton(texts) {
    for (const button of document.querySelectorAll("button")) {
      if (texts.includes(button.textContent.trim()) && !button.disabled) {
        button.click();
        return true;
      }
    }
    return false;
  }

  // viser's own controls of the docked panel: collapse it to a rail, or expand the rail again.
  function togglePanel() {
    const expand = document.querySelector(
      "[data-dock-minimize-all][aria-expanded='false'], [data-dock-region-collapse][aria-expanded='false']");
    const control = expand || document.querySelector("[data-dock-region-collapse]");
    if (control) control.click();
  }

  function typingInto(target) {
    if (!(target instanceof Element)) return false;
    if (target.closest("input, textarea, select, [contenteditable='true'], [role='combobox'], [role='slider']"))
      return true;
    return false;
  }

  document.addEventListener("keydown", (event) => {
    if (event.ctrlKey || event.altKey || event.metaKey || event.defaultPrevented) return;
    const key = event.key.length === 1 ? event.key.toLowerCase() : event.key;
    const action = SHORTCUTS[key];
    if (!action || typingInto(event.target) || !shortcutsOn()) return;
    // Space on a focused button or folder header is that control's own.
    if (key === " " && event.target instanceof Element && event.target.closest("button, [role='button']")) return;
    event.preventDefault();
    action();
  });

  function update() {
    ensureRegions();
    nameIconButtons();
    nameInputs();
    makeFoldersButtons();
    describeCanvas();
    mirrorStatus();
    showCaption();
  }

  let scheduled = false;
  new MutationObserver(() => {
    if (scheduled) return;
    scheduled = true;
    requestAnimationFrame(() => { scheduled = false; update(); });
  }).observe(document.documentElement, { subtree: true, childList: true, characterData: true, attributes: true,
                                           attributeFilter: ["class", "style", "data-clip"] });
  update();
})();
