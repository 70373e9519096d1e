"""Generate a synthetic LawBreaker-format JSON record (the benchmark's input).

    python benchmarks/make_lawbreaker_record.py OUT.json [--states 30000] [--seed 0]

Every state has the fields LawBreaker's bridge writes (``bridge/lgsvl_method.py``; docs/records.md §3),
with the same nesting and the same per-obstacle payload as LawBreaker's example record
(polygon, measurements, ...), so parsing costs what a real record costs. The ego drives
along a straight road through a sequence of signalised junctions; up to five NPC vehicles
come and go; the light cycles green / yellow / red.
"""

from __future__ import annotations

import argparse
import json
import math
import random
from pathlib import Path


def _xyz(x: float, y: float, z: float = 10.5) -> dict:
    return {"x": x, "y": y, "z": z}


def _obstacle(name: str, oid: int, x: float, y: float, theta: float, speed: float, dist: float) -> dict:
    length, width = 4.5665, 2.0909
    c, s = math.cos(theta), math.sin(theta)
    corners = [
        _xyz(x + u * c - v * s, y + u * s + v * c)
        for u, v in ((length / 2, width / 2), (-length / 2, width / 2), (-length / 2, -width / 2), (length / 2, -width / 2))
    ]
    velocity = _xyz(speed * c, speed * s, 0.0)
    return {
        "id": oid,
        "position": _xyz(x, y),
        "theta": theta,
        "velocity": velocity,
        "speed": speed,
        "length": length,
        "width": width,
        "height": 1.356,
        "polygonPointList": corners,
        "trackingTime": 0.06,
        "type": 5,
        "timestamp": 1638179458.69,
        "pointCloudList": [],
        "dropsList": [],
        "acceleration": _xyz(0.0, 0.0, 0.0),
        "anchorPoint": _xyz(x, y),
        "bbox2d": {"xmin": 0.0, "ymin": 0.0, "xmax": 0.0, "ymax": 0.0},
        "subType": 3,
        "measurementsList": [
            {
                "sensorId": "velodyne128",
                "id": oid,
                "position": _xyz(x, y),
                "theta": theta,
                "length": length,
                "width": width,
                "height": 1.356,
                "velocity": velocity,
                "type": 5,
                "subType": 3,
                "timestamp": 1638179458.69,
            }
        ],
        "heightAboveGround": 0.0,
        "positionCovarianceList": [],
        "velocityCovarianceList": [],
        "accelerationCovarianceList": [],
        "name": name,
        "distToEgo": dist,
    }


def make_record(states: int, seed: int = 0) -> dict:
    rng = random.Random(seed)
    trace = []
    seq = 306419
    x = 0.0
    speed = 8.0
    junction_spacing = 300.0
    for i in range(states):
        seq += rng.choice([2, 3, 5, 10])
        speed = min(15.0, max(0.0, speed + rng.uniform(-0.5, 0.5)))
        x += speed * 0.08
        to_junction = junction_spacing - (x % junction_spacing)
        phase = (i // 200) % 3
        light = {"containLights": False}
        if to_junction < 120:
            light = {
                "containLights": True,
                "trafficLightList": [{"color": (3, 2, 1)[phase], "id": "signal_182", "blink": False}],
                "trafficLightStopLine": to_junction - 1.0,
            }
        obstacles, names = [], []
        for k in range(rng.randint(0, 5)):
            d = rng.uniform(5.0, 80.0)
            names.append((f"npc{k + 1}", d))
            obstacles.append(_obstacle(f"npc{k + 1}", k + 1, x + d + 5, 3.5 * rng.choice([0, 1]), 0.0, rng.uniform(0, 12), d))
        nearest = min(names, key=lambda item: item[1])[0] if names else None
        ahead = names[0][0] if names and rng.random() < 0.5 else None
        trace.append(
            {
                "timestamp": seq,
                "ego": {
                    "pose": {
                        "position": _xyz(553441.7 + x, 4182361.2),
                        "orientation": {"qx": 0.0, "qy": 0.0, "qz": 0.0, "qw": 1.0},
                        "linearVelocity": _xyz(speed, 0.0, 0.0),
                        "linearAcceleration": _xyz(rng.uniform(-1, 1), 0.0, 0.0),
                        "angularVelocity": _xyz(0.0, 0.0, 0.0),
                        "heading": 0.0,
                        "linearAccelerationVrf": _xyz(0.0, 0.0, 0.0),
                        "angularVelocityVrf": _xyz(0.0, 0.0, 0.0),
                        "eulerAngles": _xyz(0.0, 0.0, 0.0),
                    },
                    "size": {"length": 4.7, "width": 2.06},
                    "Chasis": {
                        "lowBeamOn": False,
                        "highBeamOn": False,
                        "turnSignal": rng.choice([0, 0, 0, 1, 2]),
                        "speed": speed,
                        "hornOn": False,
                        "engineOn": True,
                        "gear": 1,
                        "brake": 0.0,
                        "day": 25,
                        "hours": 17,
                        "minutes": (51 + i // 740) % 60,
                        "seconds": (i * 60 // 740) % 60,
                        "error_code": 0,
                    },
                    "currentLane": {"currentLaneId": "lane_540", "turn": 0, "number": 4},
                    "crosswalkAhead": 200,
                    "junctionAhead": to_junction if to_junction < 200 else 200,
                    "stopSignAhead": 200,
                    "stoplineAhead": to_junction - 1.0 if to_junction < 200 else 200,
                    "planning_of_turn": 0,
                    "isTrafficJam": False,
                    "isOverTaking": False,
                    "isLaneChanging": False,
                    "isTurningAround": False,
                    "PriorityNPCAhead": False,
                    "PriorityPedsAhead": False,
                },
                "truth": {
                    "obsList": obstacles,
                    "NearestNPC": nearest,
                    "minDistToEgo": min((d for _, d in names), default=200),
                    "nearestGtObs": nearest,
                    "NPCAhead": ahead,
                    "PedAhead": None,
                    "NPCOpposite": None,
                    "npcClassification": {
                        "NextToEgo": [],
                        "OntheDifferentRoad": [],
                        "IntheJunction": [],
                        "EgoInjunction_Lane": [],
                        "EgoInjunction_junction": [],
                    },
                },
                "traffic_lights": light,
            }
        )
    return {
        "ScenarioName": "synthetic",
        "MapVariable": "",
        "map": "san_francisco",
        "time": {"hour": 12, "minute": 0},
        "weather": {"rain": 0.0, "sunny": 0.1, "wetness": 0.0, "fog": 0.0},
        "ego": {"ID": "ego_vehicle", "name": "gt_sensors", "groundTruthPerception": True},
        "npcList": [],
        "pedestrianList": [],
        "obstacleList": [],
        "AgentNames": [f"npc{k}" for k in range(1, 6)],
        "groundTruthPerception": True,
        "testFailures": [],
        "testResult": "PASS",
        "minEgoObsDist": 5.0,
        "destinationReached": True,
        "completed": True,
        "trace": trace,
    }


def write_record(path: Path, states: int = 30_000, seed: int = 0) -> None:
    Path(path).write_text(json.dumps(make_record(states, seed)))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--states", type=int, default=30_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    write_record(args.out, args.states, args.seed)
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e6:.1f} MB, {args.states} states)")
