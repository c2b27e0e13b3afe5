# Copyright 2026 xr_planner_ros contributors
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Conversions between rclpy QoS profiles and the QoS stored in rosbag2 metadata.

The recorder stores what each publisher *offers* (as the ROS graph reports it)
and subscribes with a profile compatible with all of them; the player
publishes with the recorded profile so that, in particular, latched
(TRANSIENT_LOCAL) topics stay latched. The policy choices follow rosbag2's.
"""

from dataclasses import dataclass
from typing import Sequence

from rclpy.duration import Duration, Infinite
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                QosReliability, QosTime)

from .storage import (INFINITE_QOS_TIME, LEGACY_INFINITE_QOS_TIME, NANOSECONDS_PER_SECOND,
                      UNSPECIFIED_QOS_TIME)

DEFAULT_PUBLISH_DEPTH = 10
"""History depth of a replay publisher when the bag does not tell it (rosbag2's default)."""

RECORD_QUEUE_DEPTH = 1000
"""Subscription queue of the recorder: room for seconds of 500 Hz data during a stall."""


@dataclass(frozen=True)
class AdaptedQos:
    """
    A QoS profile chosen from recorded offers.

    Attributes
    ----------
    profile : rclpy.qos.QoSProfile
        The profile to use.
    consistent : bool
        False if the offers disagreed and a fallback was used (worth a warning).

    """

    profile: QoSProfile
    consistent: bool


def _qos_time(duration: Duration) -> QosTime:
    if duration == Infinite:
        return INFINITE_QOS_TIME
    seconds, nanoseconds = divmod(duration.nanoseconds, NANOSECONDS_PER_SECOND)
    return QosTime(seconds, nanoseconds)


def _duration(value: QosTime):
    """Return a finite, non-zero recorded duration as rclpy Duration, else None (default)."""
    if value in (INFINITE_QOS_TIME, LEGACY_INFINITE_QOS_TIME, UNSPECIFIED_QOS_TIME):
        return None
    return Duration(seconds=value.sec, nanoseconds=value.nsec)


def offered_qos(profile: QoSProfile) -> Qos:
    """Convert a publisher's rclpy profile (from the ROS graph) to the rosbags form."""
    return Qos(
        history=QosHistory[HistoryPolicy(profile.history).name],
        depth=int(profile.depth),
        reliability=QosReliability[ReliabilityPolicy(profile.reliability).name],
        durability=QosDurability[DurabilityPolicy(profile.durability).name],
        deadline=_qos_time(profile.deadline),
        lifespan=_qos_time(profile.lifespan),
        liveliness=QosLiveliness[LivelinessPolicy(profile.liveliness).name],
        liveliness_lease_duration=_qos_time(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(profile.avoid_ros_namespace_conventions),
    )


def subscription_qos(offers: Sequence[Qos], depth: int = RECORD_QUEUE_DEPTH) -> QoSProfile:
    """
    Return a subscription profile compatible with every offer, as ``ros2 bag record`` does.

    RELIABLE only if all publishers are reliable, TRANSIENT_LOCAL (to receive
    latched messages) only if all publishers are transient-local.
    """
    all_reliable = all(item.reliability == QosReliability.RELIABLE for item in offers)
    all_latched = bool(offers) and all(
        item.durability == QosDurability.TRANSIENT_LOCAL for item in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if all_reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if all_latched
                    else DurabilityPolicy.VOLATILE))


def _reliability(value: QosReliability) -> ReliabilityPolicy:
    if value in (QosReliability.BEST_EFFORT, QosReliability.BEST_AVAILABLE):
        return ReliabilityPolicy[value.name]
    return ReliabilityPolicy.RELIABLE


def _durability(value: QosDurability) -> DurabilityPolicy:
    if value in (QosDurability.TRANSIENT_LOCAL, QosDurability.BEST_AVAILABLE):
        return DurabilityPolicy[value.name]
    return DurabilityPolicy.VOLATILE


def _liveliness(value: QosLiveliness) -> LivelinessPolicy:
    if value == QosLiveliness.MANUAL_BY_TOPIC:
        return LivelinessPolicy.MANUAL_BY_TOPIC
    return LivelinessPolicy.AUTOMATIC


def _depth(offers: Sequence[Qos]) -> int:
    depths = [item.depth for item in offers
              if item.history == QosHistory.KEEP_LAST and item.depth > 0]
    return max(depths, default=DEFAULT_PUBLISH_DEPTH)


def publisher_qos(offers: Sequence[Qos]) -> AdaptedQos:
    """
    Return the profile to replay a topic with, from the QoS recorded for it.

    Reliability, durability, liveliness, deadline, lifespan and lease come from
    the recording when all offers agree; otherwise (or without any record) the
    ROS default (RELIABLE, VOLATILE) is used and ``consistent`` is False.
    """
    if not offers:
        return AdaptedQos(QoSProfile(depth=DEFAULT_PUBLISH_DEPTH), True)
    first = offers[0]
    agree = all((item.reliability, item.durability, item.liveliness)
                == (first.reliability, first.durability, first.liveliness) for item in offers)
    if not agree:
        return AdaptedQos(QoSProfile(depth=_depth(offers)), False)
    profile = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=_depth(offers),
                         reliability=_reliability(first.reliability),
                         durability=_durability(first.durability),
                         liveliness=_liveliness(first.liveliness))
    for name, value in (('deadline', first.deadline), ('lifespan', first.lifespan),
                        ('liveliness_lease_duration', first.liveliness_lease_duration)):
        duration = _duration(value)
        if duration is not None:
            setattr(profile, name, duration)
    return AdaptedQos(profile, True)
