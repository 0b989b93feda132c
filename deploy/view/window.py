"""The view's windows: ``run_live`` (`pega view`, a window on a running colony; subscribes only)
and ``run_replay`` (`pega replay DIR`, a recording played at a chosen speed)."""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path

import pygame

from .controls import LIVE_HINT, REPLAY_HINT, Controls
from .geometry import ViewOptions, viewport
from .model import LiveModel
from .recording import Recording
from .render import DEFAULT, Renderer, render, render_recorded
from .theme import OVERLAY, TEXT, TEXT_DIM


class WindowError(RuntimeError):
    """No window could be opened."""


def _open_window(size: tuple[int, int], caption: str) -> pygame.Surface:
    try:
        pygame.display.init()
        pygame.font.init()
        screen = pygame.display.set_mode(size, pygame.RESIZABLE)
    except pygame.error as exc:
        raise WindowError(f"cannot open a window ({exc}); without a screen use SDL_VIDEODRIVER=dummy "
                          "or `pega replay --gif`") from None
    pygame.display.set_caption(caption)
    pygame.key.set_repeat(300, 60)
    return screen


def draw_overlay(surface: pygame.Surface, lines: list[str], options: ViewOptions,
                 renderer: Renderer | None = None) -> None:
    """A message box in the middle of the arena viewport (window only, never in exports)."""
    texts = (renderer or DEFAULT).texts
    if not lines:
        return
    vp = viewport(surface.get_size(), options)
    surfs = [texts.text(s, 26 if i == 0 else 18, TEXT if i == 0 else TEXT_DIM) for i, s in enumerate(lines)]
    bw = max(s.get_width() for s in surfs) + 32
    bh = sum(s.get_height() + 4 for s in surfs) + 24
    box = pygame.Surface((bw, bh), pygame.SRCALPHA, 32)
    box.fill(OVERLAY)
    bx, by = vp.centerx - bw // 2, vp.centery - bh // 2
    surface.blit(box, (bx, by))
    y = by + 12
    for s in surfs:
        surface.blit(s, (vp.centerx - s.get_width() // 2, y))
        y += s.get_height() + 4


_HINT_BOXES: dict[tuple[int, int], pygame.Surface] = {}


def draw_hint(surface: pygame.Surface, text: str, options: ViewOptions, renderer: Renderer | None = None) -> None:
    """The key hint line at the bottom of the arena viewport (window only)."""
    vp = viewport(surface.get_size(), options)
    surf = (renderer or DEFAULT).texts.text(text, 16, TEXT)
    w, h = surf.get_width() + 10, surf.get_height() + 6
    box = _HINT_BOXES.get((w, h))
    if box is None:
        box = _HINT_BOXES[(w, h)] = pygame.Surface((w, h), pygame.SRCALPHA, 32)
        box.fill(OVERLAY)
    surface.blit(box, (vp.x, vp.bottom - h))
    surface.blit(surf, (vp.x + 5, vp.bottom - h + 3))


# -- live ---------------------------------------------------------------------------------------
def _connect_loop(endpoint: str, colony: str, model: LiveModel, stop: threading.Event, holder: dict,
                  credentials=None) -> None:
    """Open a client session (retrying while no router answers) and listen; never publishes.
    The payloads go to ``model`` undecoded: it decodes only the newest state, on the window's thread."""
    from pega.services import bus
    from pega.services.listener import ColonyListener

    while not stop.is_set():
        try:
            session = bus.open_client(endpoint, credentials=credentials, connect_timeout_ms=1000)
        except Exception as exc:  # no router yet: try again
            if "error" not in holder:
                print(f"pega view: no router at {endpoint} yet; retrying", file=sys.stderr, flush=True)
            holder["error"] = str(exc).split(" at ")[0]
            stop.wait(0.5)
            continue
        if stop.is_set():
            session.close()
            return
        holder["listener"] = ColonyListener(session, colony, on_state=model.on_state_bytes,
                                            on_status=model.on_status_bytes, on_end=model.on_end_bytes, raw=True)
        holder["session"] = session
        holder.pop("error", None)
        return


def lower_priority() -> str:
    """Let this process (and the threads it starts afterwards) use only CPU the colony leaves:
    SCHED_IDLE on Linux, else nice 19. Returns what was applied."""
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        return "SCHED_IDLE"
    except (AttributeError, OSError):
        pass
    try:
        os.nice(19)
        return "nice 19"
    except (AttributeError, OSError):
        return "normal"


def run_live(endpoint: str, colony: str, size=(1100, 700), fps: float = 30.0,
             seconds: float | None = None, exit_on_end: bool = False, snapshot: Path | None = None,
             report: bool = False, low_priority: bool = True, credentials: Path | None = None) -> int:
    """`pega view`: a window on a running colony (subscribes only). Returns an exit code.

    ``credentials``: the monitor's file of a secure colony (a ``tls/`` endpoint: its TLS files beside).

    Starts before the colony exists (retries the router, shows "waiting for colony state"), keeps
    the last frame when the colony ends ("ended"); ``exit_on_end`` closes it then instead, and
    ``snapshot`` saves the last frame shown as PNG on exit; ``report`` prints frames drawn,
    states received and the CPU time used, as one JSON line on exit. With ``low_priority`` (the
    default) the view runs under SCHED_IDLE, so it never takes a core from the colony's lockstep."""
    import signal

    priority = lower_priority() if low_priority else "normal"  # first: threads started later inherit it
    model = LiveModel()
    options = ViewOptions(title=f"colony {colony}")
    stop = threading.Event()
    holder: dict = {}
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.set())
    screen = _open_window(size, f"pega view - {colony} @ {endpoint}")
    connector = threading.Thread(target=_connect_loop, args=(endpoint, colony, model, stop, holder, credentials),
                                 name="pega-view-connect", daemon=True)
    connector.start()
    controls = Controls(options)
    clock = pygame.time.Clock()
    t_end = time.monotonic() + seconds if seconds else float("inf")
    dirty, overlay_key = True, None
    frames, t0, cpu0 = 0, time.monotonic(), time.process_time()
    try:
        while not stop.is_set() and not controls.quit and time.monotonic() < t_end:
            for event in pygame.event.get():
                dirty |= controls.handle(event, model.state)
                if event.type == pygame.VIDEORESIZE:
                    screen = pygame.display.get_surface()
            if not controls.paused:
                dirty |= model.pump()
            lines = _live_overlay(model, controls, endpoint, colony, holder)
            if lines != overlay_key:
                dirty, overlay_key = True, lines
            if dirty:
                stats = model.current_stats()
                render(screen, model.state, stats.fitness_by_robot(), options, stats)
                draw_overlay(screen, list(lines), options)
                draw_hint(screen, LIVE_HINT, options)
                pygame.display.flip()
                dirty = False
                frames += 1
            if exit_on_end and model.end_reason() is not None:
                break
            clock.tick(fps)
    except KeyboardInterrupt:
        pass
    finally:
        stop.set()
        connector.join(timeout=3.0)  # at most one connection attempt (1 s) in flight
        if snapshot is not None:
            Path(snapshot).parent.mkdir(parents=True, exist_ok=True)
            pygame.image.save(screen, str(snapshot))
        if report:
            import json

            wall = time.monotonic() - t0
            print(json.dumps({"frames": frames, "states": model.states_seen, "wall_s": round(wall, 3),
                              "cpu_s": round(time.process_time() - cpu0, 3), "priority": priority}), flush=True)
        signal.signal(signal.SIGTERM, previous)
        session = holder.get("session")
        if session is not None:
            holder["listener"].close()
            session.close()
        pygame.display.quit()
    return 0


def _live_overlay(model: LiveModel, controls: Controls, endpoint: str, colony: str, holder: dict) -> tuple:
    if model.state is None:
        if "session" not in holder:
            return ("waiting for colony state", f"connecting to {endpoint} ...")
        return ("waiting for colony state", f"colony {colony!r} at {endpoint}")
    reason = model.end_reason()
    if reason is not None:
        return ("ended", f"run {model.run}: {reason} - last frame kept (q quits)")
    if controls.paused:
        return ("paused", "space resumes")
    if model.last_state_wall is not None and time.monotonic() - model.last_state_wall > 5.0:
        return ("no state for 5 s", "the colony may have stopped")
    return ()


# -- replay -------------------------------------------------------------------------------------
def run_replay(rec: Recording, speed: float = 10.0, size=(1100, 700), fps: float = 30.0,
               seconds: float | None = None, t_from: float | None = None, t_to: float | None = None,
               options: ViewOptions | None = None) -> int:
    """`pega replay DIR`: play a recording in the view's window at ``speed`` simulated s per wall s."""
    options = options or ViewOptions(title=f"replay {Path(rec.source).name}")
    screen = _open_window(size, f"pega replay - {rec.source}")
    controls = Controls(options)
    clock = pygame.time.Clock()
    lo = rec.t_start if t_from is None else t_from
    hi = rec.t_end if t_to is None else min(t_to, rec.t_end)
    t_play, last = lo, time.monotonic()
    t_end = time.monotonic() + seconds if seconds else float("inf")
    shown, overlay_key, dirty = None, None, True
    try:
        while not controls.quit and time.monotonic() < t_end:
            for event in pygame.event.get():
                dirty |= controls.handle(event, rec.states[rec.index_at(t_play)])
                if event.type == pygame.VIDEORESIZE:
                    screen = pygame.display.get_surface()
                if event.type == pygame.KEYDOWN:
                    i = rec.index_at(t_play)
                    if event.key == pygame.K_RIGHT:
                        t_play = rec.times[min(len(rec) - 1, i + 1)]
                    elif event.key == pygame.K_LEFT:
                        t_play = rec.times[max(0, i - 1)]
                    elif event.key == pygame.K_RIGHTBRACKET:
                        speed *= 2
                    elif event.key == pygame.K_LEFTBRACKET:
                        speed /= 2
                    elif event.key == pygame.K_HOME:
                        t_play = lo
                    dirty = True
            now = time.monotonic()
            if not controls.paused:
                t_play = min(hi, t_play + (now - last) * speed)
            last = now
            i = rec.index_at(t_play)
            if t_play >= hi:
                lines = ("end of recording", "Home restarts, q quits")
            elif controls.paused:
                lines = ("paused", "space resumes")
            else:
                lines = ()
            if i != shown or lines != overlay_key:
                dirty = True
            if dirty:
                render_recorded(screen, rec, i, options)
                draw_overlay(screen, list(lines), options)
                draw_hint(screen, f"{speed:g}x   " + REPLAY_HINT, options)
                pygame.display.flip()
                shown, overlay_key, dirty = i, lines, False
            clock.tick(fps)
    except KeyboardInterrupt:
        pass
    finally:
        pygame.display.quit()
    return 0
