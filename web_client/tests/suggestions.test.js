// Suggested pairs as ghosts: the state (accept, move, drop, all at once), and the net editor that
// asks the server, draws them on both meshes, lists them and undoes their edits.

import { afterEach, beforeEach, describe, expect, it } from 'vitest';
import { ApiClient, ApiError } from '../src/api/ApiClient.js';
import { FeatureFileBuilder } from '../src/features/FeatureFileBuilder.js';
import { LOW_CONFIDENCE, SuggestionSet, confidenceText, splitSuggested } from '../src/features/Suggestions.js';
import { installFakeDocument } from './support/fakeDom.js';
import { makeEditor } from './support/fakes.js';

let restoreDocument;
beforeEach( () => {

	restoreDocument = installFakeDocument();

} );
afterEach( () => restoreDocument() );

const $ = ( id ) => document.getElementById( id );

// What POST /jobs/suggest answers: three pairs, the last doubtful.
const response = () => ( {
	features: { features: [] },
	suggestions: [
		{ feature: 2, a: { vertex: 10, point: [ 10, 0, 0 ] }, b: { vertex: 20, point: [ 20, 0, 0 ] }, confidence: 0.91 },
		{ feature: 3, a: { vertex: 11, point: [ 11, 0, 0 ] }, b: { vertex: 21, point: [ 21, 0, 0 ] }, confidence: 0.64 },
		{ feature: 4, a: { vertex: 12, point: [ 12, 0, 0 ] }, b: { vertex: 22, point: [ 22, 0, 0 ] }, confidence: 0.2 },
	],
	alignment: { method: 'features', rms: 0.01 },
} );

describe( 'SuggestionSet', () => {

	it( 'takes the suggestions in order, numbered from 1, low confidence marked', () => {

		const set = new SuggestionSet().setFromResponse( response(), new FeatureFileBuilder() );
		expect( set.items.map( ( g ) => [ g.id, g.feature, g.a, g.b, g.low ] ) ).toEqual( [ [ 1, 2, 10, 20, false ], [ 2, 3, 11, 21, false ], [ 3, 4, 12, 22, true ] ] );
		expect( set.items[ 0 ].pointA ).toEqual( [ 10, 0, 0 ] );
		expect( LOW_CONFIDENCE ).toBe( 0.5 );
		expect( confidenceText( set.items[ 0 ] ) ).toBe( 'confidence 91%' );
		expect( confidenceText( set.items[ 2 ] ) ).toBe( 'confidence 20% (low)' );
		expect( set.findAt( 'b', 21 ) ).toBe( 2 );
		expect( set.findAt( 'a', 21 ) ).toBe( - 1 );

	} );

	it( 'skips entries it cannot show: no vertex, a vertex the net or an earlier one uses', () => {

		const net = new FeatureFileBuilder();
		net.addFeature( 11, 99 );
		const body = response();
		body.suggestions.push( { a: { point: [ 1, 2, 3 ] }, b: { vertex: 5 }, confidence: 1 }, { a: { vertex: 13 }, b: { vertex: 20 } }, { a: { vertex: 14 }, b: { vertex: 24 } } );
		const set = new SuggestionSet().setFromResponse( body, net );
		expect( set.items.map( ( g ) => g.id ) ).toEqual( [ 1, 3, 6 ] );
		expect( set.skipped ).toBe( 3 );
		expect( set.get( 6 ).confidence ).toBe( null );
		expect( set.get( 6 ).low ).toBe( false );
		expect( confidenceText( set.get( 6 ) ) ).toBe( 'confidence unknown' );
		expect( new SuggestionSet().setFromResponse( {}, net ).size ).toBe( 0 );

	} );

	it( 'accepts one: it becomes a feature pair of the net and leaves the ghosts', () => {

		const net = new FeatureFileBuilder();
		net.addFeature( 1, 2 );
		const set = new SuggestionSet().setFromResponse( response(), net ).select( 2 );
		expect( set.accept( 2, net ) ).toBe( 1 );
		expect( net.features ).toEqual( [ { a: 1, b: 2 }, { a: 11, b: 21 } ] );
		expect( set.items.map( ( g ) => g.id ) ).toEqual( [ 1, 3 ] );
		expect( set.selected ).toBe( null );
		expect( () => set.accept( 2, net ) ).toThrow( /no suggestion 2 \(have 1, 3\)/ );

	} );

	it( 'accepts all; one whose vertex became a feature meanwhile stays, with the reason', () => {

		const net = new FeatureFileBuilder();
		const set = new SuggestionSet().setFromResponse( response(), net );
		net.addFeature( 40, 22 ); // a person picked B 22 by hand since
		const { accepted, refused } = set.acceptAll( net );
		expect( accepted ).toEqual( [ { id: 1, feature: 1 }, { id: 2, feature: 2 } ] );
		expect( refused ).toEqual( [ { id: 3, reason: 'vertex 22 on B is already feature 0' } ] );
		expect( set.items.map( ( g ) => g.id ) ).toEqual( [ 3 ] );

	} );

	it( 'moves one side by a repick on that side; refuses a vertex taken; drops', () => {

		const net = new FeatureFileBuilder();
		net.addFeature( 7, 8 );
		const set = new SuggestionSet().setFromResponse( response(), net );
		set.startMove( 3, 'b' );
		expect( set.moving ).toEqual( { id: 3, side: 'b' } );
		expect( set.moveTo( 'a', 50, net ) ).toBe( null ); // not the side it waits for
		expect( () => set.moveTo( 'b', 8, net ) ).toThrow( /vertex 8 on B is already feature 0/ );
		expect( () => set.moveTo( 'b', 21, net ) ).toThrow( /vertex 21 on B is already suggestion 2/ );
		const moved = set.moveTo( 'b', 30, net );
		expect( [ moved.a, moved.b, moved.pointB, moved.moved, moved.low ] ).toEqual( [ 12, 30, null, true, false ] );
		expect( set.moving ).toBe( null );
		expect( confidenceText( moved ) ).toBe( 'moved by you' );
		const before = set.snapshot();
		set.drop( 1 );
		expect( set.items.map( ( g ) => g.id ) ).toEqual( [ 2, 3 ] );
		set.restore( before );
		expect( set.items.map( ( g ) => g.id ) ).toEqual( [ 1, 2, 3 ] );
		expect( set.get( 3 ).b ).toBe( 30 );
		set.dropAll();
		expect( set.size ).toBe( 0 );
		expect( () => set.startMove( 1, 'c' ) ).toThrow( /side must be/ );

	} );

} );

describe( 'NetEditor with suggested pairs', () => {

	function editorWithSuggest( answer = response() ) {

		const made = makeEditor();
		made.api.suggested = [];
		made.api.suggest = ( a, b, features, count ) => {

			made.api.suggested.push( { a, b, features, count } );
			return answer instanceof Error ? Promise.reject( answer ) : Promise.resolve( answer );

		};
		made.editor.bindControls();
		return made;

	}

	const ghostMarkers = ( view ) => view.markers.filter( ( m ) => m.ghost ).map( ( m ) => [ m.vertex, m.label, !! m.low ] );

	it( 'asks with the picked pairs and the count, then shows dimmed numbered ghosts on both meshes and lists them', async () => {

		const { editor, views, api, report } = editorWithSuggest();
		editor.pick( 'a', { vertexId: 1 } );
		editor.pick( 'b', { vertexId: 2 } );
		$( 'suggest-count' ).value = '3';
		await $( 'suggest-pairs' ).dispatch( 'click' )[ 0 ];
		expect( api.suggested ).toEqual( [ { a: 'mesh-a', b: 'mesh-b', features: { features: [ { a: 1, b: 2 } ], options: {} }, count: 3 } ] );
		expect( ghostMarkers( views.a ) ).toEqual( [ [ 10, 's1', false ], [ 11, 's2', false ], [ 12, 's3', true ] ] );
		expect( ghostMarkers( views.b ) ).toEqual( [ [ 20, 's1', false ], [ 21, 's2', false ], [ 22, 's3', true ] ] );
		expect( views.a.markers.find( ( m ) => m.label === 's3' ).title ).toBe( 'Suggestion s3: A 12 ↔ B 22, confidence 20% (low). Accept, move or drop it under Suggest pairs.' );
		// the ordinary feature is still an ordinary marker
		expect( views.a.markers.filter( ( m ) => ! m.ghost ).map( ( m ) => m.label ) ).toEqual( [ '0' ] );
		expect( $( 'suggestion-box' ).className ).toBe( 'suggestions' );
		expect( $( 'suggestion-summary' ).textContent ).toBe( '3 suggested, 1 doubtful (% = confidence)' );
		const rows = $( 'suggestion-list' ).children;
		expect( rows.map( ( li ) => li.children[ 0 ].textContent ) ).toEqual( [ 's1 · A 10 ↔ B 20 · 91%', 's2 · A 11 ↔ B 21 · 64%', 's3 · A 12 ↔ B 22 · 20%' ] );
		expect( rows[ 2 ].className ).toBe( 'ghost-row low' );
		expect( rows[ 0 ].children.slice( 1 ).map( ( b ) => b.textContent ) ).toEqual( [ '✓', 'A', 'B', '✕' ] );
		expect( report.said.info[ report.said.info.length - 1 ] ).toMatch( /^3 suggested pairs \(1 of low confidence, drawn faint\)/ );
		// a click on a ghost's label in a view marks it in both views and the list
		views.b.markers.find( ( m ) => m.label === 's2' ).onClick();
		expect( views.a.markers.find( ( m ) => m.label === 's2' ).selected ).toBe( true );
		expect( $( 'suggestion-list' ).children[ 1 ].className ).toBe( 'ghost-row selected' );
		expect( api.suggested.length ).toBe( 1 );

	} );

	it( 'accepting one adds a feature pair (undoable: the ghost comes back); accept all adds the rest', async () => {

		const { editor, views } = editorWithSuggest();
		let changes = 0;
		editor.on( 'change', () => changes ++ );
		await editor.suggest( 3 );
		// the ✓ of the second row
		$( 'suggestion-list' ).children[ 1 ].children[ 1 ].dispatch( 'click' );
		expect( editor.net.toJSON().features ).toEqual( [ { a: 11, b: 21 } ] );
		expect( ghostMarkers( views.a ).map( ( g ) => g[ 1 ] ) ).toEqual( [ 's1', 's3' ] );
		expect( views.a.markers.filter( ( m ) => ! m.ghost ).map( ( m ) => [ m.vertex, m.label ] ) ).toEqual( [ [ 11, '0' ] ] );
		expect( changes ).toBe( 1 );
		expect( $( 'undo-net' ).disabled ).toBe( false );
		expect( $( 'undo-net' ).title ).toBe( 'Undo: accept suggestion s2 (Ctrl+Z)' );
		expect( editor.undo() ).toBe( 'accept suggestion s2' );
		expect( editor.net.features ).toEqual( [] );
		expect( ghostMarkers( views.a ).map( ( g ) => g[ 1 ] ) ).toEqual( [ 's1', 's2', 's3' ] );
		$( 'accept-all-suggestions' ).dispatch( 'click' );
		expect( editor.net.toJSON().features ).toEqual( [ { a: 10, b: 20 }, { a: 11, b: 21 }, { a: 12, b: 22 } ] );
		expect( editor.suggestions.size ).toBe( 0 );
		expect( $( 'suggestion-box' ).className ).toBe( 'suggestions empty' );
		editor.undo();
		expect( editor.net.features.length ).toBe( 0 );
		expect( editor.suggestions.size ).toBe( 3 );
		editor.undo(); // the suggestion itself
		expect( editor.suggestions.size ).toBe( 0 );
		expect( editor.undo() ).toBe( null );
		expect( $( 'undo-net' ).disabled ).toBe( true );

	} );

	it( 'moves a ghost by its A/B button and a pick on that mesh, or with the move tool; drops one', async () => {

		const { editor, views, report } = editorWithSuggest();
		await editor.suggest( 3 );
		// B of the first row, then a pick on A (the wrong mesh: only a hint), then on B
		$( 'suggestion-list' ).children[ 0 ].children[ 3 ].dispatch( 'click' );
		expect( $( 'pick-hint' ).textContent ).toBe( 'Click on B where suggestion s1 goes (Esc cancels).' );
		expect( views.b.markers.find( ( m ) => m.ghost && m.vertex === 20 ).label ).toBe( 's1 → ?' );
		editor.pick( 'a', { vertexId: 33 } );
		expect( editor.net.features ).toEqual( [] );
		expect( editor.session.pending ).toBe( null );
		editor.pick( 'b', { vertexId: 35 } );
		expect( editor.suggestions.get( 1 ).b ).toBe( 35 );
		expect( ghostMarkers( views.b )[ 0 ] ).toEqual( [ 35, 's1', false ] );
		expect( $( 'pick-hint' ).textContent ).toMatch( /^Moved suggestion s1 on B to vertex 35\./ );
		// the move tool: click the ghost, then where it goes (like a feature)
		editor.setTool( 'move-feature' );
		editor.pick( 'a', { vertexId: 12 } );
		expect( editor.suggestions.moving ).toEqual( { id: 3, side: 'a' } );
		editor.pick( 'a', { vertexId: 44 } );
		expect( [ editor.suggestions.get( 3 ).a, editor.suggestions.get( 3 ).low ] ).toEqual( [ 44, false ] );
		expect( editor.net.features ).toEqual( [] );
		// a move onto a vertex that is taken says so and keeps waiting
		editor.setTool( 'pick' );
		editor.moveSuggestion( 2, 'a' );
		editor.pick( 'a', { vertexId: 44 } );
		expect( report.said.error.map( ( e ) => e.message ) ).toEqual( [ 'Suggestions: vertex 44 on A is already suggestion 3' ] );
		editor.cancelPending();
		expect( editor.suggestions.moving ).toBe( null );
		// drop (✕) and undo brings it back where it was moved
		$( 'suggestion-list' ).children[ 2 ].children[ 4 ].dispatch( 'click' );
		expect( editor.suggestions.items.map( ( g ) => g.id ) ).toEqual( [ 1, 2 ] );
		editor.undo();
		expect( editor.suggestions.get( 3 ).a ).toBe( 44 );
		editor.undo(); // the move-tool move
		expect( editor.suggestions.get( 3 ).a ).toBe( 12 );
		$( 'drop-all-suggestions' ).dispatch( 'click' );
		expect( ghostMarkers( views.a ) ).toEqual( [] );

	} );

	it( 'shows the server\'s error, and drops the ghosts (and the undo steps) with a mesh change', async () => {

		const { editor, report } = editorWithSuggest( new ApiError( 422, 'invalid_features', 'suggest needs at least 3 picked pairs or none (got 2)', {} ) );
		expect( await editor.suggest( 4 ) ).toBe( null );
		expect( report.said.error[ 0 ].message ).toMatch( /at least 3 picked pairs/ );
		expect( $( 'suggest-pairs' ).disabled ).toBe( false );
		editor.suggestions.setFromResponse( response(), editor.net );
		editor.pick( 'a', { vertexId: 1 } );
		editor.pick( 'b', { vertexId: 1 } );
		expect( editor.history.length ).toBe( 1 );
		editor.meshChanged( 'a' );
		expect( editor.suggestions.size ).toBe( 0 );
		expect( editor.history.length ).toBe( 0 );

	} );

	it( 'undoes ordinary net edits too (Undo, Ctrl+Z): a pair, a chain, a clear', () => {

		const { editor } = editorWithSuggest();
		editor.pick( 'a', { vertexId: 1 } );
		editor.pick( 'b', { vertexId: 2 } );
		editor.pick( 'a', { vertexId: 3 } );
		editor.pick( 'b', { vertexId: 4 } );
		expect( editor.net.toJSON().chains ).toEqual( [ [ 0, 1 ] ] );
		editor.clear();
		expect( editor.net.features ).toEqual( [] );
		expect( editor.undo() ).toBe( 'clear the net' );
		expect( editor.net.toJSON().chains ).toEqual( [ [ 0, 1 ] ] );
		expect( editor.undo() ).toBe( 'pick on B at vertex 4' );
		expect( editor.net.features ).toEqual( [ { a: 1, b: 2 } ] );
		expect( editor.session.pending ).toEqual( { side: 'a', vertex: 3 } );
		expect( editor.history.length ).toBe( 1 );

	} );

} );

describe( 'feature files with suggestions (polymorph suggest --out)', () => {

	// Two picked pairs with a chain and a tangent, then the three suggested ones appended.
	const file = () => ( {
		features: [ { a: 1, b: 2 }, { a: 3, b: 4 }, { a: 10, b: 20 }, { a: 11, b: 21 }, { a: 12, b: 22 } ],
		chains: [ [ 0, 1 ] ],
		trajectories: [ { feature: 1, tangent_a: [ 1, 0, 0 ] } ],
		options: { complete_net: true },
		suggestions: response().suggestions.map( ( s, k ) => ( { ...s, feature: 2 + k } ) ),
		alignment: response().alignment,
	} );

	it( 'splits the suggested pairs off as ghosts, the rest stays the net', () => {

		const { net, ghosts } = splitSuggested( file() );
		expect( net ).toEqual( { features: [ { a: 1, b: 2 }, { a: 3, b: 4 } ], chains: [ [ 0, 1 ] ], trajectories: [ { feature: 1, tangent_a: [ 1, 0, 0 ] } ], options: { complete_net: true } } );
		expect( ghosts.map( ( g ) => [ g.feature, g.a.vertex, g.b.vertex, g.confidence ] ) ).toEqual( [ [ 2, 10, 20, 0.91 ], [ 3, 11, 21, 0.64 ], [ 4, 12, 22, 0.2 ] ] );

	} );

	it( 'shifts later indices when a suggested pair is not last; keeps pairs a chain uses; takes vertices from the pair', () => {

		const f = file();
		// the suggestion in the middle: feature 1 (A 3, B 4), without its own vertices
		f.suggestions = [ { feature: 1, confidence: 0.7 } ];
		f.chains = [ [ 0, 2 ] ];
		f.trajectories = [ { feature: 3, tangent_a: [ 0, 1, 0 ] } ];
		const { net, ghosts } = splitSuggested( f );
		expect( net.features.length ).toBe( 4 );
		expect( net.chains ).toEqual( [ [ 0, 1 ] ] );
		expect( net.trajectories ).toEqual( [ { feature: 2, tangent_a: [ 0, 1, 0 ] } ] );
		expect( ghosts ).toEqual( [ { feature: 1, confidence: 0.7, a: { vertex: 3, point: undefined }, b: { vertex: 4, point: undefined } } ] );
		const chained = file();
		chained.chains = [ [ 0, 3 ] ];
		expect( splitSuggested( chained ).ghosts ).toBe( null );
		expect( splitSuggested( chained ).net.features.length ).toBe( 5 );
		expect( splitSuggested( { features: [] } ) ).toEqual( { net: { features: [] }, ghosts: null } );

	} );

	it( 'Load shows them as ghosts (one undo step)', () => {

		const { editor, views, report } = makeEditor();
		editor.load( JSON.stringify( { ...file(), meshes: { a: { id: 'x' } } } ) );
		expect( editor.net.toJSON().features ).toEqual( [ { a: 1, b: 2 }, { a: 3, b: 4 } ] );
		expect( editor.suggestions.items.map( ( g ) => [ g.id, g.a, g.b, g.low ] ) ).toEqual( [ [ 1, 10, 20, false ], [ 2, 11, 21, false ], [ 3, 12, 22, true ] ] );
		expect( views.b.markers.filter( ( m ) => m.ghost ).length ).toBe( 3 );
		expect( report.said.info[ report.said.info.length - 1 ] ).toBe( 'Loaded 2 features, 1 chains and 3 suggested pairs (ghosts to accept, move or drop).' );
		editor.undo();
		expect( [ editor.net.features.length, editor.suggestions.size ] ).toEqual( [ 0, 0 ] );

	} );

} );

describe( 'ApiClient.suggest', () => {

	it( 'posts mesh ids, the feature file and the count; reads suggestions[]', async () => {

		const calls = [];
		const answers = [ { status: 200, body: response() }, { status: 200, body: { features: {} } }, { status: 422, body: { error: { code: 'invalid_features', message: 'need 3 pairs', details: {} } } } ];
		const api = new ApiClient( 'http://h' );
		api.fetch = async ( url, init ) => {

			calls.push( { url, init } );
			const a = answers.shift();
			return { ok: a.status < 300, status: a.status, text: async () => JSON.stringify( a.body ) };

		};
		const body = await api.suggest( 'ma', 'mb', { features: [ { a: 1, b: 2 } ], options: {} }, 5 );
		expect( body.suggestions.length ).toBe( 3 );
		expect( calls[ 0 ].url ).toBe( 'http://h/api/v1/jobs/suggest' );
		expect( calls[ 0 ].init.method ).toBe( 'POST' );
		expect( JSON.parse( calls[ 0 ].init.body ) ).toEqual( { mesh_a: 'ma', mesh_b: 'mb', features: { features: [ { a: 1, b: 2 } ], options: {} }, count: 5 } );
		await expect( api.suggest( 'ma', 'mb', { features: [] }, 5 ) ).rejects.toThrow( /no "suggestions" array/ );
		const e = await api.suggest( 'ma', 'mb', { features: [] }, 5 ).catch( ( x ) => x );
		expect( [ e.status, e.code, e.message ] ).toEqual( [ 422, 'invalid_features', 'need 3 pairs' ] );

	} );

} );
