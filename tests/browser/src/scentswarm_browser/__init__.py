"""Drive scentswarm's web view in headless Chromium: start runs and viewers,
open pages, read ``window.scentswarm``, check pixels, take screenshots."""
