"""``movrec tag-editor``: Autotag (thesis chapter II) for recordings, a local web page over a bag's timeline.

:mod:`.recording` holds the bag in arrays and runs the motion detector over it,
:mod:`.model` the tag operations and their rules, :mod:`.session` the editing state
(detection, save and merge, reload, export; no HTTP), :mod:`.server` the page and its
JSON API (127.0.0.1 only); ``static/`` is the page itself (plain HTML/CSS/JS,
nothing fetched from elsewhere).
"""
