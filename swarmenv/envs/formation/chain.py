"""The chain-formation controller (line, column, wedge, diamond) with roles assigned on the fly."""

from __future__ import annotations

import numpy as np

from swarmenv.envs.formation.config import FormationConfig
from swarmenv.envs.formation.shapes import CHAINS, chain_place

__all__ = ["ChainController", "sensed"]


def sensed(obs: np.ndarray, k: int):
    """(present, range, bearing, id) of the ``k`` neighbour entries, each ``[B, R, k]``."""
    nb = obs[..., 1:1 + 4 * k].reshape(*obs.shape[:2], k, 4)
    return nb[..., 0] > 0.5, nb[..., 1], nb[..., 2], nb[..., 3].astype(np.int64)


def _gather(state: np.ndarray, ids: np.ndarray) -> np.ndarray:
    """``state[b, ids[b, i, j]]``: what each sensed neighbour broadcasts."""
    return state[np.arange(ids.shape[0])[:, None, None], ids]


def _pick(values: np.ndarray, index: np.ndarray) -> np.ndarray:
    """``values[b, i, index[b, i]]`` for values ``[B, R, k, ...]``."""
    idx = index.reshape(*index.shape, 1, *([1] * (values.ndim - 3)))
    return np.take_along_axis(values, idx, 2)[:, :, 0]


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.maximum(norm, 1e-12), norm


def _slide(v: np.ndarray, normal: np.ndarray, blocked: np.ndarray) -> np.ndarray:
    """Velocities with their part along ``normal`` (toward something in the way) removed
    where ``blocked``; a robot heading almost straight at it passes it on the left."""
    slide = v - (v * normal).sum(-1, keepdims=True) * normal
    speed = np.linalg.norm(v, axis=-1, keepdims=True)
    left = np.stack([-normal[..., 1], normal[..., 0]], -1)
    slide = np.where(np.linalg.norm(slide, axis=-1, keepdims=True) < 0.3 * speed, speed * left, slide)
    return np.where(blocked[..., None], slide, v)


class ChainController:
    """Chain formations with roles assigned on the fly (Navarro's survey, §2.5).

    A *conductor* (the lowest id alive) holds its place; every other robot joins the chain
    by taking the free place beside a robot at the end of an arm, its *friend*, and then
    keeps that place relative to its friend (distance and angle from the formation's shape).
    Robots talk only to the neighbours they sense: each broadcasts its role (in the chain or
    not, arm, depth) and where it believes the conductor is. As in the survey, join
    messages travel along the chain to the conductor, so everyone knows the arms' lengths
    and, with the conductor's place, where the free places are: robots outside the chain
    head for the nearest one they may take (see ``_allowed``), keeping clear of the chain
    so that every robot of it keeps its friend among the neighbours it senses. A robot's
    belief comes from the chain itself when it sees it, else from the neighbour whose
    belief is freshest, else from its own carried along by its motion. When several claim
    a free place, the friend gives it to the closest, and only once it is settled itself.
    The conductor opens one arm (line, column) or two (wedge, diamond); each arm takes
    robots until it holds half the followers, rounded up. Every robot hears which ids are
    alive (the survey's alive broadcast): when a robot drops out, its follower takes over
    its friend and the chain closes up; when the conductor drops out, the head of its left
    arm conducts.
    """

    def __init__(self, config: FormationConfig, formation: str, gain: float = 1.0,
                 avoid: float = 0.3, keep_off: float = 1.0, settle: float = 0.15,
                 patience: int = 30, clear: float = 1.2) -> None:
        if formation not in CHAINS:
            raise ValueError(f"unknown chain formation {formation!r}; valid: {', '.join(CHAINS)}")
        self.formation, self.two_arms = formation, formation in ("wedge", "diamond")
        self.k, self.spacing = config.max_neighbours, config.spacing
        self.v_max, self.step_m = config.v_max, config.v_max * config.dt
        self.gain, self.avoid, self.keep_off, self.settle = gain, avoid, keep_off, settle
        self.patience, self.clear = patience, clear
        self.goal_at = 1 + 4 * config.max_neighbours
        self.joined: np.ndarray | None = None

    def reset(self, n_worlds: int) -> None:
        """Forget every role (a new episode)."""
        self.joined = None

    def _start(self, alive: np.ndarray) -> None:
        shape = alive.shape
        self.joined = np.zeros(shape, dtype=bool)
        self.conductor = np.zeros(shape, dtype=bool)
        self.friend = np.full(shape, -1, dtype=np.int64)
        self.arm = np.zeros(shape, dtype=np.int64)
        self.depth = np.zeros(shape, dtype=np.int64)
        self.anchor = np.zeros((*shape, 2))  # where I think the conductor is, relative to me
        self.age = np.full(shape, np.inf)  # hops and steps since that came from the chain
        self.memory = np.zeros((*shape, 2))  # my place (in the chain) or my goal, relative to me
        self.has_goal = np.zeros(shape, dtype=bool)  # outsiders: saw the chain, know a free place
        self.home = np.zeros((*shape, 2))  # where I last saw anyone, relative to me
        self.sees_friend = np.zeros(shape, dtype=bool)
        self.unseen = np.zeros(shape, dtype=np.int64)  # steps since I last saw my friend
        self.circling = np.zeros(shape, dtype=np.int64)  # going round the chain: +1 left, −1 right
        self.alive = alive.copy()

    def _place(self, arm, depth, n) -> np.ndarray:
        return chain_place(self.formation, arm, depth, n, self.spacing)

    def _link(self, arm, depth, n) -> np.ndarray:
        """A place relative to the place before it on its arm."""
        depth = np.asarray(depth)
        return self._place(arm, depth, n) - self._place(arm, np.maximum(depth - 1, 0), n)

    def _lengths(self) -> np.ndarray:
        follower = self.joined & ~self.conductor
        return np.stack([(follower & (self.arm == a)).sum(1) for a in (1, 2)], 1)

    # ------------------------------------------------------------------ roles
    def _bury(self, died: np.ndarray, alive: np.ndarray) -> None:
        """Robots that dropped out leave the chain; their followers close it up, starting
        from where they last saw them (the place two links ahead may be out of sight)."""
        before = self.alive.sum(1)
        for b, k in np.argwhere(died):
            n0, n1 = before[b], alive[b].sum()
            follows = np.nonzero(self.joined[b] & (self.friend[b] == k))[0]
            at_k = {int(f): self.memory[b, f] - self._link(self.arm[b, f], self.depth[b, f], n0)
                    for f in follows}  # where each follower last saw k
            if self.conductor[b, k] and len(follows):
                new = follows[np.argmin(self.arm[b, follows])]  # the left arm's head conducts
                ahead = self._link(self.arm[b, new], 1, n0)  # the new conductor, from k
                self.conductor[b, new], self.friend[b, new] = True, -1
                self.arm[b, new] = self.depth[b, new] = 0
                for f in follows[follows != new]:
                    self.friend[b, f] = new
                    self.memory[b, f] = at_k[int(f)] + ahead + self._link(self.arm[b, f], 1, n1)
            else:
                for f in follows:
                    self.friend[b, f] = self.friend[b, k]
                    self.memory[b, f] = (at_k[int(f)] - self._link(self.arm[b, k], self.depth[b, k], n0)
                                         + self._link(self.arm[b, f], self.depth[b, k], n1))
                    self.depth[b, f] = self.depth[b, k]
            self.unseen[b, follows] = 0
            self.joined[b, k] = self.conductor[b, k] = False
            self.friend[b, k] = -1

    def _roles(self, alive: np.ndarray) -> None:
        """Elect conductors, pass depths and arms down the chain, keep the arms balanced."""
        for b in np.nonzero(~(self.conductor & alive).any(1) & alive.any(1))[0]:
            c = int(np.argmax(alive[b]))
            self.joined[b] = self.conductor[b] = False
            self.friend[b] = -1
            self.joined[b, c] = self.conductor[b, c] = True
            self.arm[b, c] = self.depth[b, c] = 0
        follower = self.joined & ~self.conductor
        f = np.where(self.friend >= 0, self.friend, 0)
        lost = follower & ~np.take_along_axis(self.joined, f, 1)
        self.joined &= ~lost
        follower &= ~lost
        self.depth = np.where(follower, np.take_along_axis(self.depth, f, 1) + 1, self.depth)
        by_friend = follower & ~np.take_along_axis(self.conductor, f, 1)
        self.arm = np.where(by_friend, np.take_along_axis(self.arm, f, 1), self.arm)
        if self.two_arms:  # the end of an arm longer than half the swarm joins anew
            lengths = self._lengths()
            tail = follower & ~self._followed().any(-1)
            mine = np.take_along_axis(lengths, np.clip(self.arm - 1, 0, 1), 1)
            leave = tail & (mine > (alive.sum(1) // 2)[:, None])
            self.joined &= ~leave
            self.friend = np.where(leave, -1, self.friend)

    def _followed(self) -> np.ndarray:
        """Whether each robot has a follower on arm 1 and on arm 2 ``[B, R, 2]``."""
        follower = self.joined & ~self.conductor
        out = np.zeros((*follower.shape, 3), dtype=bool)
        b, i = np.nonzero(follower)
        out[b, self.friend[b, i], self.arm[b, i]] = True
        return out[..., 1:]

    def _open(self, alive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Which arms take the next robot ``[B, 2]``, and the robots that offer a place on
        each arm now ``[B, R, 2]``."""
        follower = self.joined & ~self.conductor
        lengths = self._lengths()
        if self.two_arms:
            # each arm takes robots until it holds half the followers (rounded up): both
            # grow at once, and the finished arms differ by one at most
            arms = lengths < (alive.sum(1) // 2)[:, None]
        else:
            arms = np.stack([np.ones(len(alive), bool), np.zeros(len(alive), bool)], -1)
        arms &= (self.joined.sum(1) < alive.sum(1))[:, None]
        # only a robot settled in its place offers the next one: a place beside a moving
        # robot moves with it, and a newcomer could lose sight of its friend on the way
        settled = self.conductor | (follower & self.sees_friend
                                    & (np.linalg.norm(self.memory, axis=-1) < self.settle * self.spacing))
        on_arm = np.stack([self.conductor | (follower & (self.arm == a)) for a in (1, 2)], -1)
        offers = on_arm & ~self._followed() & arms[:, None, :] & (settled & alive)[..., None]
        return arms, offers

    # ----------------------------------------------------------------- acting
    def act(self, obs: np.ndarray) -> np.ndarray:
        present, rng, bearing, ids = sensed(obs, self.k)
        alive = obs[..., 0] >= 0
        if self.joined is None or self.joined.shape != alive.shape:
            self._start(alive)
        died = self.alive & ~alive
        if died.any():
            self._bury(died, alive)
        self.alive = alive.copy()
        self._roles(alive)
        n = alive.sum(1)
        rel = np.stack([rng * np.cos(bearing), rng * np.sin(bearing)], axis=-1)  # [B, R, k, 2]
        arms_open, offers = self._open(alive)
        allowed = self._allowed(arms_open)
        self._claim(present, rel, ids, offers, n, allowed)
        follower = self.joined & ~self.conductor
        outsider = alive & ~self.joined

        # followers keep their place beside their friend, remembered while out of sight
        mine = self._link(self.arm, self.depth, n[:, None])
        is_friend = present & (ids == self.friend[..., None])
        seen = is_friend.any(-1)
        self.memory = np.where((follower & seen)[..., None], (rel * is_friend[..., None]).sum(2) + mine,
                               self.memory)
        self.sees_friend = seen
        # at the remembered place for a while and still no friend in sight: lost, so leave
        # (my followers leave after me and all join again)
        self.unseen = np.where(seen, 0, self.unseen + 1)
        gone = (follower & (self.unseen > self.patience)
                & (np.linalg.norm(self.memory, axis=-1) < 0.1 * self.spacing))
        self.joined &= ~gone
        outsider |= gone
        v = np.where((self.joined & ~self.conductor)[..., None], self.gain * self.memory, 0.0)

        # everyone keeps an estimate of where the conductor is (relative to itself): exact
        # from any robot of the chain in sight, else the freshest a neighbour broadcasts,
        # else its own, carried along by its motion; its age counts the hops and steps since
        # the estimate came from the chain
        in_chain = present & _gather(self.joined, ids)
        near = np.argmin(np.where(in_chain, rng, np.inf), -1)
        sees_chain = in_chain.any(-1)
        j = _pick(ids, near)
        from_chain = _pick(rel, near) - self._place(np.take_along_axis(self.arm, j, 1),
                                                    np.take_along_axis(self.depth, j, 1), n[:, None])
        mine_at = self.memory - self._place(self.arm, self.depth, n[:, None])
        nb_age = np.where(present, _gather(self.age, ids), np.inf) + 1.0
        fresh = np.argmin(nb_age, -1)
        via = _pick(rel + _gather(self.anchor, ids), fresh)
        take = _pick(nb_age, fresh) < self.age + 1.0
        self.anchor = np.where(self.joined[..., None], mine_at,
                               np.where(sees_chain[..., None], from_chain,
                                        np.where(take[..., None], via, self.anchor)))
        self.age = np.where(self.joined | sees_chain, 0.0,
                            np.where(take, _pick(nb_age, fresh), self.age + 1.0))
        self.age[~alive] = np.inf
        # outsiders head for the nearest free place they may take; one reached with no chain in sight was
        # a wrong estimate (dead reckoning drifts when robots jostle): forget it
        lengths = self._lengths()
        ends = self._place(np.array([1, 2]), lengths + 1, n[:, None])  # [B, 2, 2], from the conductor
        goals = self.anchor[:, :, None, :] + ends[:, None, :, :]  # [B, R, 2, 2]
        dist = np.where(allowed, np.linalg.norm(goals, axis=-1), np.inf)
        goal = _pick(goals, np.argmin(dist, -1))
        wrong = outsider & ~sees_chain & (np.linalg.norm(goal, axis=-1) < 0.1 * self.spacing)
        self.age = np.where(wrong, np.inf, self.age)
        self.has_goal = outsider & np.isfinite(self.age)
        self.memory = np.where(outsider[..., None], goal, self.memory)
        any_seen = present.any(-1)
        home_dir, home_len = _unit(self.home)
        lost = ~any_seen & (home_len[..., 0] > 1e-6)
        go = np.where(self.has_goal[..., None], goal, np.where(lost[..., None], self.v_max * home_dir, 0.0))
        v = np.where(outsider[..., None], self.gain * go, v)
        want = v.copy()
        # outsiders keep apart, and clear of the chain: then every robot of it has its
        # friend (at R) among the closest neighbours it senses, however big the crowd
        # (no pushing into the crowd either: a crowd pressed together would hide the chain
        # from the robots in it, since each senses only its closest neighbours)
        keep = self.keep_off * self.spacing
        unit = rel / np.maximum(rng, 1e-9)[..., None]
        for j in range(self.k):
            close = outsider & present[:, :, j] & (rng[:, :, j] < keep) & (rng[:, :, j] > 1e-9)
            u = unit[:, :, j]
            toward = np.maximum((v * u).sum(-1, keepdims=True), 0.0)
            back = self.avoid * (keep - rng[:, :, j])[..., None] * u
            v = np.where(close[..., None], v - toward * u - back, v)
        # (except right at the free place: closing arms leave no room to stand clear there);
        # heading into the chain, they go round it, keeping to one side until the way is free
        clear = self.clear * self.spacing
        # (only the outsider closest to its free place among those it senses steps in)
        to_goal = np.where(self.has_goal, np.linalg.norm(self.memory, axis=-1), np.inf)
        rivals = present & _gather(outsider, ids) & (_gather(to_goal, ids) < to_goal[..., None])
        first = (to_goal < self.spacing) & ~rivals.any(-1)
        guard = outsider & ~first
        nearest = np.argmin(np.where(in_chain, rng, np.inf), -1)
        r_c = _pick(rng, nearest)
        unit = rel / np.maximum(rng, 1e-9)[..., None]
        u_c = _pick(unit, nearest)
        near_chain = in_chain.any(-1) & (r_c < clear + 0.5 * self.spacing)
        guard &= near_chain
        # the decisions follow the goal's direction alone (the crowd's nudges would make
        # robots start and stop going round at every step)
        aim, _ = _unit(want)
        into = (aim * u_c).sum(-1)
        speed = np.linalg.norm(v, axis=-1)
        left = np.stack([-u_c[..., 1], u_c[..., 0]], -1)
        side = np.where((left * aim).sum(-1) >= 0, 1, -1)
        start = guard & (self.circling == 0) & (into > 0.5) & (r_c < clear + 0.1 * self.spacing)
        self.circling = np.where(start, side, self.circling)
        self.circling = np.where(~guard | (into < -0.1), 0, self.circling)
        around = (self.circling[..., None] * speed[..., None] * left
                  + (r_c - clear)[..., None] * u_c)
        slide = v - np.maximum((v * u_c).sum(-1), 0.0)[..., None] * u_c
        slide = slide - np.maximum(clear - r_c, 0.0)[..., None] * u_c
        v = np.where((guard & (self.circling != 0))[..., None], around,
                     np.where(guard[..., None], slide, v))
        # anyone moving slides past a robot right in its way rather than pushing into it
        ahead = (unit * _unit(v)[0][:, :, None, :]).sum(-1) > 0.5
        block = np.where(present & (rng < 0.4 * self.spacing) & (rng > 1e-9) & ahead, rng, np.inf)
        first = np.argmin(block, -1)
        v = _slide(v, _pick(unit, first), np.isfinite(_pick(block, first)))
        # the conductor holds still, or walks to the goal slowly enough to be followed
        g_on = obs[..., self.goal_at] > 0.5
        g = obs[..., self.goal_at + 1, None] * np.stack([np.cos(obs[..., self.goal_at + 2]),
                                                         np.sin(obs[..., self.goal_at + 2])], -1)
        v = np.where(self.conductor[..., None], np.where(g_on[..., None], 0.3 * g, 0.0), v)
        v = v / self.v_max / 2.0  # close the error in about two seconds
        v_dir, v_len = _unit(v)
        v = np.where(v_len > 1.0, v_dir, v)
        v[~alive] = 0.0
        centroid = (rel * present[..., None]).sum(2) / np.maximum(present.sum(-1), 1)[..., None]
        self.memory = self.memory - v * self.step_m  # my own motion moves what I remember
        self.anchor = self.anchor - v * self.step_m
        self.home = np.where(any_seen[..., None], centroid, self.home - v * self.step_m)
        return v

    def _allowed(self, arms_open: np.ndarray) -> np.ndarray:
        """The arms each robot may join ``[B, R, 2]``: any open arm, except in two-arm
        formations while both take robots: then robots with odd ids join the left arm and
        those with even ids the right. (Going for the nearer arm end sends most of the crowd
        after one arm, which grows away from the other; the last robots then walk round the
        formation to the far end. Split by id, each arm keeps its own crowd: at seeds 1 and
        2026 the 100-robot wedge formed within 7200 steps in 6 of 6 worlds this way, and in
        5 of 6 within 12000 steps by nearness.)"""
        allowed = np.repeat(arms_open[:, None, :], self.alive.shape[1], axis=1)
        if self.two_arms:
            odd = np.arange(allowed.shape[1]) % 2 == 1
            mine = np.stack([odd, ~odd], -1)[None]
            allowed = np.where((allowed & mine).any(-1, keepdims=True), allowed & mine, allowed)
        return allowed

    def _claim(self, present, rel, ids, offers, n, allowed) -> None:
        """Outsiders that see a free place they may take claim it; each friend takes its
        closest claimer."""
        place = rel[..., None, :] + _gather(self._link(np.array([1, 2]), self.depth[..., None] + 1,
                                                       n[:, None, None]), ids)  # [B, R, k, 2, 2]
        dist = np.where(present[..., None] & _gather(offers, ids) & allowed[:, :, None, :],
                        np.linalg.norm(place, axis=-1), np.inf)
        flat = dist.reshape(*dist.shape[:2], -1)
        choice = np.argmin(flat, -1)
        best = np.take_along_axis(flat, choice[..., None], -1)[..., 0]
        wb, wi = np.nonzero(self.alive & ~self.joined & np.isfinite(best))
        if not len(wb):
            return
        nb, arm = np.divmod(choice[wb, wi], 2)
        j = ids[wb, wi, nb]
        order = np.lexsort((wi, best[wb, wi], arm, j, wb))
        key = np.stack([wb, j, arm], 1)[order]
        first = np.ones(len(order), dtype=bool)
        first[1:] = (key[1:] != key[:-1]).any(1)
        keep = order[first]
        wb, wi, j, arm, nb = wb[keep], wi[keep], j[keep], arm[keep], nb[keep]
        self.joined[wb, wi] = True
        self.friend[wb, wi] = j
        self.arm[wb, wi] = np.where(self.conductor[wb, j], arm + 1, self.arm[wb, j])
        self.depth[wb, wi] = self.depth[wb, j] + 1
        self.memory[wb, wi] = place[wb, wi, nb, arm]
        self.unseen[wb, wi] = 0
