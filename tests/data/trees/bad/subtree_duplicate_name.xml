<!-- expect line 5 "Duplicate SubTree path 'step'": two SubTree instances with the same name in one tree (BT.CPP refuses duplicate SubTree paths) -->
<root BTCPP_format="4" main_tree_to_execute="Main">
  <BehaviorTree ID="Main">
    <Sequence><SubTree ID="LegStep" name="step" leg="{swing_leg}"/>
      <SubTree ID="LegStep" name="step" leg="{swing_leg}"/></Sequence>
  </BehaviorTree>
  <BehaviorTree ID="LegStep">
    <NonProbeStep leg="{leg}"/>
  </BehaviorTree>
</root>
