<?xml version="1.0" encoding="UTF-8"?>
<!-- probe_walk.xml with BT.CPP scripting (docs/xml-trees.md): a Script sets a counter at the
     start, and each probing step that found a foothold that held adds one to it, from an
     _onSuccess on its SubTree. `@probed_steps` is the main tree's entry, so the count is the
     same key wherever the SubTree sits. -->
<root BTCPP_format="4" main_tree_to_execute="ProbeWalk">
  <BehaviorTree ID="ProbeWalk">
    <Sequence name="count and walk">
    <Script name="reset the count" code="probed_steps := 0"/>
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
    </Sequence>
  </BehaviorTree>

  <!-- One leg's step: probing for probe legs, follow-the-leader for the rest. -->
  <BehaviorTree ID="LegStep">
    <Fallback name="step by kind">
      <Sequence name="probing step">
        <IsProbeLeg leg="{leg}"/>
        <SubTree ID="ProbeWithFallback" leg="{leg}" _onSuccess="@probed_steps += 1"/>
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
