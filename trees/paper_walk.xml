<?xml version="1.0" encoding="UTF-8"?>
<!-- The paper's probe-before-step walk, exactly (Tennakoon et al., Sec. III, Fig. 2): each
     probe tests the probe point alone. The shipped probe_walk also tests the spots the
     follower feet will stand on (docs/region-probing.md).
     Each step moves the next leg of the crawl gait. A probe leg (a front leg) tests its
     primary foothold first; on a collapse it puts the foot back and tests the alternative
     10 cm behind; a second collapse stops the walk safely. Any other leg steps onto
     footholds the front legs have tested. The walk succeeds once the body passes the goal. -->
<root BTCPP_format="4" main_tree_to_execute="PaperWalk">
  <BehaviorTree ID="PaperWalk">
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
      <ProbeStep name="probe primary" leg="{leg}" foothold="primary"/>
      <Sequence name="try the alternative">
        <CollapseFallback leg="{leg}"/>
        <ProbeStep name="probe alternative" leg="{leg}" foothold="alternative"/>
      </Sequence>
      <StopOnSecondCollapse leg="{leg}"/>
    </Fallback>
  </BehaviorTree>
</root>
