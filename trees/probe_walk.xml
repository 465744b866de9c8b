<?xml version="1.0" encoding="UTF-8"?>
<!-- Probe-before-step, region-aware: the paper's walk (Tennakoon et al., Sec. III, Fig. 2;
     exactly: paper_walk.xml) with each probe testing the whole foothold region, every spot a
     foot of this gait will stand on for it (the follower spots 2 and 4 cm behind the probe
     point, rearmost first, then the point: the homogeneity check of the paper's Sec. VIII).
     Each step moves the next leg of the crawl gait. A probe leg (a front leg) tests its
     primary foothold first; on a collapse (or a push that fell short) it puts the foot back
     and tests the alternative 10 cm behind; a second failure stops the walk safely. Any
     other leg steps onto footholds the front legs have tested. The walk succeeds once the
     body passes the goal. -->
<root BTCPP_format="4" main_tree_to_execute="ProbeWalk">
  <BehaviorTree ID="ProbeWalk">
    <Fallback name="walk">
      <KeepRunningUntilFailure name="until goal or stop">
        <Sequence name="step">
          <Inverter name="not at goal">
            <GoalReached/>
          </Inverter>
          <NextSwingLeg leg="{swing_leg}"/>
          <SubTree ID="LegStep" leg="{swing_leg}"/>
        </Sequence>
      </KeepRunningUntilFailure>
      <GoalReached name="crossed?"/>
    </Fallback>
  </BehaviorTree>

  <!-- One leg's step: probing for probe legs, follow-the-leader for the rest. -->
  <BehaviorTree ID="LegStep">
    <Fallback name="step by kind">
      <Sequence name="probing step">
        <IsProbeLeg leg="{leg}"/>
        <SubTree ID="ProbeWithFallback" leg="{leg}"/>
      </Sequence>
      <Sequence name="non-probing step">
        <Inverter name="not a probe leg">
          <IsProbeLeg leg="{leg}"/>
        </Inverter>
        <NonProbeStep leg="{leg}"/>
      </Sequence>
    </Fallback>
  </BehaviorTree>

  <!-- Probe the primary foothold; on a collapse fall back to the alternative; stop on a
       second collapse (StopOnSecondCollapse always fails, ending the walk). -->
  <BehaviorTree ID="ProbeWithFallback">
    <Fallback name="probe with fallback">
      <ProbeStep name="probe primary" leg="{leg}" foothold="primary" spots="region"/>
      <Sequence name="try the alternative">
        <CollapseFallback leg="{leg}"/>
        <ProbeStep name="probe alternative" leg="{leg}" foothold="alternative" spots="region"/>
      </Sequence>
      <StopOnSecondCollapse leg="{leg}"/>
    </Fallback>
  </BehaviorTree>
</root>
